"""The FPGA devices and families the generator knows, and the DSP cost of one multiply.

The one table of DSP costs: the auto-K search, the estimates in the manifest and the
report, and the benchmarks all read it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from generator.contract.errors import ConfigError

if TYPE_CHECKING:
    from .plan import Plan

# DSP blocks of one W x W multiply, per family.
# stratix-v: Intel, Stratix V Device Overview (ID 683258), 1.11 Table 11 (9x9 = 1/3 block,
#   18x18 = 1/2, 27x27 = 1, 36x36 = 2 variable-precision DSP blocks).
# xc7, cyclonev: what Yosys's mapping (synth_xilinx / synth_intel_alm) instantiates for one
#   fx_mul, measured for W = 16, 24, 32 in tests/test_synth.py (DSP48E1 is 25 x 18 signed;
#   Yosys splits wider operands into 24- and 17-bit unsigned chunks on xc7; on Cyclone V a
#   32 x 32 product is two 27x27 and two 18x18 = 3 blocks).


def _xc7(w: int) -> float:
    a = 1 if w <= 25 else 1 + math.ceil((w - 25) / 24)
    b = 1 if w <= 18 else 1 + math.ceil((w - 18) / 17)
    return float(a * b)


def _cyclonev(w: int) -> float:
    for bits, blocks in ((18, 0.5), (27, 1.0), (36, 3.0)):
        if w <= bits:
            return blocks
    raise ValueError(w)


def _stratix_v(w: int) -> float:
    for bits, blocks in ((9, 1 / 3), (18, 0.5), (27, 1.0), (36, 2.0)):
        if w <= bits:
            return blocks
    raise ValueError(w)


@dataclass(frozen=True)
class Family:
    name: str
    dsp_unit: str
    cost: object  # W -> DSP blocks per multiplier
    source: str

    def per_multiplier(self, width: int) -> float:
        return self.cost(width)  # type: ignore[operator]


FAMILIES: dict[str, Family] = {
    "stratix-v": Family(
        "stratix-v", "variable-precision DSP blocks", _stratix_v,
        "Intel, Stratix V Device Overview (ID 683258), 1.11 Variable Precision DSP Block, "
        "Table 11: 9x9 = 1/3 block, 18x18 = 1/2, 27x27 = 1, 36x36 = 2"),
    "xc7": Family("xc7", "DSP48E1 slices", _xc7,
                  "Yosys synth_xilinx -family xc7 mapping of one fx_mul (measured)"),
    "cyclonev": Family("cyclonev", "variable-precision DSP blocks", _cyclonev,
                       "Yosys synth_intel_alm -family cyclonev mapping of one fx_mul "
                       "(measured)"),
}


@dataclass(frozen=True)
class Device:
    name: str
    family: str
    dsp: int
    source: str
    # the other resources, in the units synthesis counts them in for the family (None:
    # not known here, so not checked): LUTs (xc7: LUT6; Intel: ALUTs, two per ALM),
    # flip-flops, block RAMs (xc7: RAMB36; Stratix V: M20K; Cyclone V: M10K)
    lut: int | None = None
    ff: int | None = None
    bram: int | None = None
    capacity_source: str = ""


DEVICES: dict[str, Device] = {
    "stratix-v-5sgsd8": Device(
        "stratix-v-5sgsd8", "stratix-v", 1963,
        "the paper's Table II (MAX4 board, 1,963 DSP blocks = 3,926 18x18 multipliers)",
        lut=2 * 262_400, ff=4 * 262_400, bram=2_567,
        capacity_source="Intel, Stratix V Device Overview (ID 683258), GS device features: "
                        "5SGSD8 262,400 ALMs, 2,567 M20K blocks; an ALM holds two ALUTs and "
                        "four registers (Stratix V Device Handbook, ID 683665, 1.1.5)"),
    "xc7vx690t": Device(
        "xc7vx690t", "xc7", 3600,
        "Xilinx 7 Series product table (DS180): 3,600 DSP48E1 slices",
        lut=433_200, ff=866_400, bram=1_470,
        capacity_source="Xilinx 7 Series FPGAs Data Sheet: Overview (DS180), Virtex-7 T: "
                        "XC7VX690T 108,300 slices (4 LUT6 and 8 flip-flops each), 1,470 "
                        "36 Kb block RAMs"),
    "cyclonev-5csxc6": Device("cyclonev-5csxc6", "cyclonev", 112,
                              "Intel Cyclone V product table: 5CSXC6, 112 variable-precision "
                              "DSP blocks"),
}
DEFAULT_FAMILY = "stratix-v"  # the unit of a bare dsp_budget: the paper's part


def dsp_estimate(plan: Plan, family: str) -> float:
    """DSP blocks of the plan's multipliers on ``family`` (fractions rounded up)."""
    per = FAMILIES[family].per_multiplier(plan.width)
    return math.ceil(plan.multipliers * per - 1e-9)


def estimates(plan: Plan) -> dict[str, dict[str, object]]:
    """The plan's DSP estimate on every family, with the cost of one multiply and its source."""
    out: dict[str, dict[str, object]] = {}
    for name, fam in FAMILIES.items():
        out[name] = {
            "dsp": dsp_estimate(plan, name), "dsp_unit": fam.dsp_unit,
            "per_multiplier": fam.per_multiplier(plan.width),
            "multipliers": plan.multipliers, "width": plan.width, "source": fam.source,
        }
    return out


def check_device(name: str) -> None:
    """A ConfigError unless ``name`` is a known device."""
    if name not in DEVICES:
        raise ConfigError(
            f"'hardware.device' = {name!r} is not a known device; allowed: "
            f"{', '.join(DEVICES)}"
        )
