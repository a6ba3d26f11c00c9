"""What a design needs of a device, in all four resources, and whether it fits.

Three sources, each used where it is the best available figure:

* **xc7** (the xc7vx690t): Yosys ``synth_xilinx`` counts, measured (DSP48E1, LUT, FF,
  RAMB36-equivalents).
* **Stratix V** (the paper's 5SGSD8): Yosys has no Stratix-V flow, so the need is
  *estimated*: DSP blocks from the plan's multiplier count and the documented cost of one
  multiply (:mod:`generator.hw.devices`); ALUTs, registers and block RAMs from the
  **measured Cyclone V** counts (``synth_intel_alm``), because Cyclone V and Stratix V
  share the ALM architecture (two ALUTs and four registers an ALM), and an M10K block's
  contents fit one M20K block (so the M10K count bounds the M20K count from above).
  The ALM figure is the ALUT count halved: a lower bound (perfect packing); the fit is
  checked on ALUTs against two per ALM.
* **Cyclone V** (the 5CSXC6): Yosys ``synth_intel_alm`` counts, measured.

A device fits only if every resource with a known capacity fits; resources whose capacity
or need is unknown are listed as not checked, never counted as fitting.
"""

from __future__ import annotations

import math
from typing import Any

from generator.hw.devices import DEVICES, Device

RESOURCES = ("dsp", "lut", "ff", "bram")

STRATIX_V_METHOD = {
    "dsp": "plan estimate: multipliers x DSP blocks per multiply (Stratix V Table 11)",
    "lut": "Cyclone V ALUTs measured by Yosys (same ALM architecture), 20 per MLAB (LUT RAM); "
           "ALMs >= ALUTs / 2",
    "ff": "Cyclone V registers measured by Yosys (same ALM architecture: four an ALM)",
    "bram": "Cyclone V M10K blocks measured by Yosys; an M10K's contents fit one M20K",
}
UNITS = {
    "stratix-v": {"dsp": "variable-precision DSP blocks", "lut": "ALUTs", "ff": "registers",
                  "bram": "M20K"},
    "xc7": {"dsp": "DSP48E1", "lut": "LUT6, with the LUT RAMs' sites", "ff": "flip-flops",
            "bram": "RAMB36"},
    "cyclonev": {"dsp": "variable-precision DSP blocks", "lut": "ALUTs", "ff": "registers",
                 "bram": "M10K"},
}


# LUT sites a LUT-RAM or shift-register cell occupies: xc7 (7 Series CLB guide, UG474: a
# RAM32M/RAM64M is the four LUTs of a SLICEM, a RAM32X1D/RAM64X1D two, an SRL one) and
# Cyclone V (an MLAB is a LAB of ten ALMs: twenty ALUTs).
LUT_SITES = {
    "xc7": {"RAM32M": 4, "RAM64M": 4, "RAM128X1D": 4, "RAM256X1S": 4, "RAM32X1D": 2,
            "RAM64X1D": 2, "RAM128X1S": 2, "RAM32X1S": 1, "RAM64X1S": 1, "SRL16E": 1,
            "SRLC32E": 1},
    "cyclonev": {"MISTRAL_MLAB": 20},
}


def lut_need(target: str, r: dict[str, Any]) -> int:
    """The LUTs (xc7) or ALUTs (Cyclone V) a synthesis result occupies: its logic LUTs plus
    the LUT sites its LUT RAMs and shift registers take (from its cell counts)."""
    cells = r.get("cells") or {}
    return r["lut"] + sum(n * cells.get(cell, 0) for cell, n in LUT_SITES.get(target, {}).items())


def stratix_v_need(dsp_estimate: float, cyclonev: dict[str, Any] | None) -> dict[str, Any]:
    """The Stratix-V estimate: DSP from the plan, the rest from a Cyclone V Yosys run."""
    need: dict[str, Any] = {"dsp": dsp_estimate, "lut": None, "ff": None, "bram": None,
                            "basis": "estimate", "method": dict(STRATIX_V_METHOD)}
    if cyclonev:
        lut = lut_need("cyclonev", cyclonev)
        need.update(lut=lut, ff=cyclonev["ff"], bram=cyclonev["bram"])
        need["alm_min"] = math.ceil(lut / 2)
    return need


def needs(resources: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Per family, what the design needs: ``resources`` is the manifest's ``resources``
    (``estimate`` from the plan, ``yosys`` from ``python -m generator synth``)."""
    est = resources.get("estimate", {})
    ys = resources.get("yosys", {})
    out: dict[str, dict[str, Any]] = {
        "stratix-v": stratix_v_need(est.get("stratix-v", {}).get("dsp", 0), ys.get("cyclonev")),
    }
    for family in ("xc7", "cyclonev"):
        if family in ys:
            r = ys[family]
            out[family] = {"dsp": r["dsp"], "lut": lut_need(family, r), "ff": r["ff"],
                           "bram": r["bram"], "basis": f"measured: {r['flow']}"}
        else:
            out[family] = {"dsp": est.get(family, {}).get("dsp"), "lut": None, "ff": None,
                           "bram": None, "basis": "plan estimate (DSP only; no synthesis yet)"}
    return out


def fit(device: Device, need: dict[str, Any]) -> dict[str, Any]:
    """Each resource's need, capacity and share, and the verdict: ``fits`` only when every
    resource is known and within capacity."""
    rows, unknown, over = [], [], []
    for res in RESOURCES:
        have = device.dsp if res == "dsp" else getattr(device, res)
        want = need.get(res)
        if have is None or want is None:
            unknown.append(res)
            rows.append({"resource": res, "need": want, "have": have, "share": None})
            continue
        share = want / have
        if want > have:
            over.append(res)
        rows.append({"resource": res, "need": want, "have": have, "share": share})
    ok = [r for r in RESOURCES if r not in over and r not in unknown]
    if over:
        verdict = f"does NOT fit ({', '.join(over)} over)"
    elif unknown:
        verdict = (f"not known: {', '.join(unknown)} not measured or capacity unknown"
                   + (f"; {', '.join(ok)} within capacity" if ok else ""))
    else:
        verdict = "fits"
    return {"device": device.name, "family": device.family, "rows": rows, "over": over,
            "unchecked": unknown, "verdict": verdict}


def fits(resources: dict[str, Any]) -> list[dict[str, Any]]:
    """:func:`fit` of the design on every known device."""
    need = needs(resources)
    return [fit(d, need[d.family]) for d in DEVICES.values()]
