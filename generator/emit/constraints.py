"""Timing constraints of a design: ``constraints/<top>.sdc`` and ``constraints/<top>.xdc``.

Both hold one ``create_clock`` on the top's ``clk`` port with the period of
``[hardware] clock_mhz``, nothing else: the design has one clock, and pin locations, I/O
standards and I/O delays belong to a board, which the generator does not know. The SDC is
what Quartus (and nextpnr's ``--sdc``) read, the XDC what Vivado reads; ``python -m
generator timing`` places and routes against the same period.
"""

from __future__ import annotations

from pathlib import Path

from generator import __version__
from generator.contract.errors import ConfigError
from generator.contract.files import atomic_write_text
from generator.hw.design import Design
from generator.hw.manifest import constraint_files

from .templating import template_environment

TEMPLATES = "constraints"  # templates/constraints/, packaged as generator.templates


def period_ns(clock_mhz: float) -> str:
    """The clock period in ns with three decimals, as the constraint files write it
    (200 MHz -> ``5.000``)."""
    if not clock_mhz > 0:
        raise ConfigError(f"'hardware.clock_mhz' = {clock_mhz!r} is not a positive frequency")
    return f"{1000.0 / clock_mhz:.3f}"


def render_constraints(design: Design) -> dict[str, str]:
    """``<top>.sdc`` and ``<top>.xdc``: file name -> text."""
    spec = design.spec
    env = template_environment(TEMPLATES)
    ctx = {"version": __version__, "config_name": spec.name,
           "config_hash": spec.config_hash(), "top": design.top,
           "clock_mhz": f"{spec.hardware.clock_mhz:g}",
           "period_ns": period_ns(spec.hardware.clock_mhz)}
    out = {}
    for rel in constraint_files(design):
        name = Path(rel).name
        template = f"clock{Path(name).suffix}.j2"
        out[name] = env.get_template(template).render(file_name=name, template=template, **ctx)
    return out


def write_constraints(design: Design, out: str | Path) -> list[Path]:
    """Write ``out/constraints/<top>.sdc`` and ``.xdc``; returns their paths."""
    folder = Path(out) / "constraints"
    written = []
    for name, text in render_constraints(design).items():
        written.append(atomic_write_text(folder / name, text))
    return written
