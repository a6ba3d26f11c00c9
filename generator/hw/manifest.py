"""A design folder's ``manifest.json``: what a host or a reader needs about the design,
and the only way from a design folder back to a :class:`~generator.hw.design.Design`."""

from __future__ import annotations

import json
import re
from dataclasses import asdict
from pathlib import Path
from typing import Any

from generator import __version__
from generator.contract.errors import ConfigError
from generator.contract.files import NAME_RULE, is_name
from generator.contract.layout import output_shapes, param_shapes
from generator.contract.spec import spec_from_dict

from .autok import choice_record
from .cycles import cycle_report
from .design import TOP, Design, elaborate
from .devices import estimates
from .stream import Status

MANIFEST = "manifest.json"
FILE_LIST = "rtl/files.f"
_REGENERATE = "regenerate it with 'python -m generator generate CONFIG --out DIR'"

CONSTRAINT_SUFFIXES = (".sdc", ".xdc")  # generator.emit.constraints writes one of each


def constraint_files(design: Design) -> list[str]:
    """The design folder's constraint files (SDC and XDC of the top's clock), as listed in
    the manifest."""
    return [f"constraints/{design.top}{suffix}" for suffix in CONSTRAINT_SUFFIXES]


def manifest(design: Design, files: list[str]) -> dict[str, Any]:
    """Everything a host or a reader needs about the generated design."""
    spec, plan = design.spec, design.plan
    rep = cycle_report(plan)
    lay = rep.layout
    result_shapes = output_shapes(spec)
    param_layout = [{"key": k, "shape": list(s)} for k, s in param_shapes(spec).items()]
    return {
        "generator": f"pechain {__version__}",
        "config_hash": spec.config_hash(),
        "spec": spec.to_dict(),
        "top": design.top,
        "files": files,
        "constraints": {"files": constraint_files(design), "clock": "clk",
                        "clock_mhz": spec.hardware.clock_mhz,
                        "period_ns": round(1000.0 / spec.hardware.clock_mhz, 3)},
        "ports": {
            "clk": "clock", "rst": "synchronous reset, active high",
            "s_axis": {"tdata_bits": spec.hardware.stream_bits, "signals": [
                "tdata", "tvalid", "tready", "tlast"]},
            "m_axis": {"tdata_bits": spec.hardware.stream_bits, "signals": [
                "tdata", "tvalid", "tready", "tlast"]},
        },
        "stream": {
            "word_bits": 32,
            "words_per_beat": lay.words_per_beat,
            "input": [
                {"section": "header", "beats": lay.header_beats,
                 "words": ["bit 0: reuse the loaded parameters; bits 31..1: zero"]},
                {"section": "parameters", "beats": lay.param_beats, "words": plan.param_words,
                 "layout": param_layout, "order": "row-major, keys in this order",
                 "present": "only when the header's reuse bit is 0"},
                {"section": "minibatch", "beats": lay.batch_beats, "words": plan.batch_words,
                 "layout": [{"key": "s", "shape": [spec.batch, spec.state_size]},
                            {"key": "a", "shape": [spec.batch, spec.action_size]},
                            {"key": "y", "shape": [spec.batch]}],
                 "order": "row-major, keys in this order; tlast on the last beat"},
            ],
            "output": [
                {"section": "status", "beats": lay.status_beats,
                 "words": ["status code", "compute cycles"]},
                {"section": "results", "beats": lay.result_beats, "words": plan.result_words,
                 "layout": [{"key": st.key, "shape": list(result_shapes[st.key])}
                            for st in plan.stores],
                 "present": "only when the status code is 0"},
            ],
            "padding": "each section starts on a new beat; unused words of its last beat "
                       "are zero on output and ignored on input",
            "status_codes": {str(s.value): s.text for s in Status},
        },
        "passes": [
            {"name": p.name, "length": p.length, "k": p.k, "cycles_per_sample": p.groups,
             "latency": p.latency, "deps": list(p.deps), "multipliers": p.multipliers,
             "multipliers_by_pe": p.multiplier_groups()}
            for p in plan.passes
        ],
        "multipliers": plan.multipliers,
        "multiplications_per_job": plan.multiplications_per_job,
        "cycles": {
            "compute": rep.compute,
            "job": rep.job,
            "job_reuse_params": rep.job_reuse,
            "ideal_compute": round(rep.ideal, 3),
            "compute_over_ideal": round(rep.ratio, 4),
            "layout": asdict(lay),
        },
        # DSP blocks of the plan's multipliers per family; synthesis adds "yosys"
        "resources": {"estimate": estimates(plan)},
        **({"auto_k": auto} if (auto := choice_record(spec, design.choice)) else {}),
    }


def read_manifest(design_dir: str | Path) -> dict[str, Any]:
    """The parsed ``manifest.json`` of a generated design folder."""
    folder = Path(design_dir)
    path = folder / MANIFEST
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(
            f"{folder} is not a generated design (no {MANIFEST}); "
            "run 'python -m generator generate CONFIG --out DIR' first"
        ) from None
    except (OSError, ValueError) as err:
        raise ConfigError(f"cannot read {path}: {err}") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("spec"), dict):
        raise ConfigError(f"{path} has no design spec ('spec'); regenerate the design")
    if "top" in doc and not is_name(doc["top"]):  # it reaches tool command lines
        raise ConfigError(f"{path}: 'top' = {doc['top']!r} is not a module name; allowed: "
                          f"{NAME_RULE}; regenerate the design")
    return doc


def manifest_top(man: dict[str, Any]) -> str:
    """The top module a manifest (:func:`read_manifest`) names: ``top``, or for a design
    generated before module prefixes, the unprefixed top."""
    return man.get("top", TOP)


def manifest_prefix(man: dict[str, Any]) -> str:
    """The module prefix of a manifest's design (``hardware.module_prefix``, validated)."""
    return spec_from_dict(man["spec"], source=MANIFEST).hardware.module_prefix


def design_top(design_dir: str | Path) -> str:
    """The top module of a generated design folder (its manifest's ``top``)."""
    return manifest_top(read_manifest(design_dir))


def load_design(design_dir: str | Path) -> Design:
    """The design a folder was generated from, elaborated again from its manifest's spec."""
    path = Path(design_dir) / MANIFEST
    return elaborate(spec_from_dict(read_manifest(design_dir)["spec"], source=str(path)))


def rtl_files(design_dir: str | Path) -> list[Path]:
    """The RTL files of a generated design folder, in ``rtl/files.f`` order (leaf modules
    first), each checked to be a file of the folder's ``rtl/`` that is there; anything else is
    a ConfigError naming the file and how to regenerate the design."""
    folder = Path(design_dir)
    rtl, listing = folder / "rtl", folder / FILE_LIST
    if not listing.is_file():
        raise ConfigError(
            f"{folder} is not a generated design (no {FILE_LIST}); "
            "run 'python -m generator generate CONFIG --out DIR' first"
        )
    try:
        names = [line.strip() for line in listing.read_text(encoding="utf-8").splitlines()
                 if line.strip()]
    except (OSError, UnicodeDecodeError) as err:
        raise ConfigError(f"cannot read {listing}: {err}; {_REGENERATE}") from None
    if not names:
        raise ConfigError(f"{listing} lists no RTL files; {_REGENERATE}")
    for name in names:
        if not re.fullmatch(r"[A-Za-z0-9_]+\.s?v", name):
            raise ConfigError(f"{listing} lists {name!r}, which is not an RTL file of the "
                              f"design folder; {_REGENERATE}")
        if not (rtl / name).is_file():
            raise ConfigError(f"{rtl / name} is missing (listed in {FILE_LIST}); {_REGENERATE}")
    return [rtl / name for name in names]
