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
    "lut": "Cyclone V ALUTs measured by Yosys (same ALM architecture); ALMs >= ALUTs / 2",
    "ff": "Cyclone V registers measured by Yosys (same ALM architecture: four an ALM)",
    "bram": "Cyclone V M10K blocks measured by Yosys; an M10K's contents fit one M20K",
}
UNITS = {
    "stratix-v": {"dsp": "variable-precision DSP blocks", "lut": "ALUTs", "ff": "registers",
                  "bram": "M20K"},
    "xc7": {"dsp": "DSP48E1", "lut": "LUT6", "ff": "flip-flops", "bram": "RAMB36"},
    "cyclonev": {"dsp": "variable-precision DSP blocks", "lut": "ALUTs", "ff": "registers",
                 "bram": "M10K"},
}


def stratix_v_need(dsp_estimate: float, cyclonev: dict[str, Any] | None) -> dict[str, Any]:
    """The Stratix-V estimate: DSP from the plan, the rest from a Cyclone V Yosys run."""
    need: dict[str, Any] = {"dsp": dsp_estimate, "lut": None, "ff": None, "bram": None,
                            "basis": "estimate", "method": dict(STRATIX_V_METHOD)}
    if cyclonev:
        need.update(lut=cyclonev["lut"], ff=cyclonev["ff"], bram=cyclonev["bram"])
        need["alm_min"] = math.ceil(cyclonev["lut"] / 2)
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
            out[family] = {"dsp": r["dsp"], "lut": r["lut"], "ff": r["ff"], "bram": r["bram"],
                           "basis": f"measured: {r['flow']}"}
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
