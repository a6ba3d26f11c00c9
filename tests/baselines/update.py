"""Re-measure the committed resource baselines: ``make baselines``.

Generates each baseline design (``tests/baselines/<name>.toml``), synthesises it per module
with the project's Yosys for every target of the baseline file, and writes the counts to
``tests/baselines/<name>.json``. Run it when a change to the RTL moves the counts on
purpose, and commit the new file with that change (tests/test_synth.py fails while the
committed counts and the measured ones differ by more than the tolerance).
"""

from __future__ import annotations

import datetime
import json
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
TARGETS = ("xc7", "cyclonev")
TOLERANCE = 0.05  # relative, per resource; and never less than SLACK cells
SLACK = 2


def measure(config: Path, out: Path) -> dict:
    design = out / config.stem
    py = [sys.executable, "-m", "generator"]
    subprocess.run([*py, "generate", str(config), "--out", str(design), "--backend", "verilog"],
                   check=True, stdout=subprocess.DEVNULL)
    targets = [a for t in TARGETS for a in ("--target", t)]
    subprocess.run([*py, "synth", str(design), "--per-module", "--jobs", "2", *targets],
                   check=True)
    man = json.loads((design / "manifest.json").read_text())
    counts = {}
    for t, r in man["resources"]["yosys"].items():
        counts[t] = {k: r[k] for k in ("dsp", "lut", "ff", "bram")} | {
            "yosys": r["yosys"], "flow": r["flow"]}
    return {"config": config.name, "config_hash": man["config_hash"],
            "generator": man["generator"], "measured": datetime.date.today().isoformat(),
            "tolerance": TOLERANCE, "slack": SLACK, "targets": counts}


def main() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        for config in sorted(HERE.glob("*.toml")):
            doc = measure(config, Path(tmp))
            path = config.with_suffix(".json")
            path.write_text(json.dumps(doc, indent=2, sort_keys=True) + "\n")
            print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
