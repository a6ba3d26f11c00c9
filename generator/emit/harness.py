"""The out-of-context timing harness of one module (``python -m generator timing``).

A module that is timed on its own is instantiated unchanged inside a generated top,
``timing_harness``, with three pins: ``clk``, ``din`` and ``dout``. Every other input bit
comes from a shift register loaded from ``din``; every output bit is registered and
reduced through registered 4-input XORs to ``dout``. So synthesis keeps all of the
module's logic, the harness adds no logic on the module's paths, and each path through the
module starts and ends at a flip-flop.
"""

from __future__ import annotations

from dataclasses import dataclass

from generator import __version__

from .templating import template_environment

TEMPLATES = "timing"  # templates/timing/, packaged as generator.templates
HARNESS = "timing_harness"  # the harness's module name
CLOCK = "clk"


@dataclass(frozen=True)
class Port:
    name: str
    direction: str  # "input" or "output"
    width: int


def xor_levels(bits: int) -> list[dict[str, object]]:
    """The registered 4:1 XOR levels that reduce ``bits`` output bits to one: each level's
    width and its source (the previous level, zero-padded to four bits per output)."""
    levels: list[dict[str, object]] = []
    source, width = "harness_out", bits
    while True:
        n = (width + 3) // 4
        pad = 4 * n - width
        levels.append({"width": n,
                       "source": f"{{{pad}'b0, {source}}}" if pad else source})
        if n == 1:
            return levels
        source, width = f"harness_x{len(levels)}", n


def harness_template_text() -> str:
    """The harness template's source (a timing result made with another is out of date)."""
    env = template_environment(TEMPLATES)
    return env.loader.get_source(env, "harness.sv.j2")[0]


def render_harness(module: str, ports: list[Port], params: list[tuple[str, str]],
                   what: str, config_name: str, config_hash: str) -> str:
    """The harness's SystemVerilog around ``module`` with ``ports`` (in declaration order)
    and ``params`` (name, Verilog literal), ``what`` a sentence on what is timed."""
    inputs = [p for p in ports if p.direction == "input" and p.name != CLOCK]
    outputs = [p for p in ports if p.direction == "output"]
    if not outputs:
        raise ValueError(f"{module} has no outputs: nothing to time")
    if any(p.direction not in ("input", "output") for p in ports):
        raise ValueError(f"{module} has an inout port: not supported by the timing harness")
    in_bits = max(1, sum(p.width for p in inputs))
    out_bits = sum(p.width for p in outputs)
    exprs, lo_in, lo_out = [], 0, 0
    for p in ports:
        if p.name == CLOCK and p.direction == "input":
            expr = CLOCK
        elif p.direction == "input":
            expr = f"harness_in[{lo_in + p.width - 1}:{lo_in}]"
            lo_in += p.width
        else:
            expr = f"harness_dut_out[{lo_out + p.width - 1}:{lo_out}]"
            lo_out += p.width
        exprs.append({"name": p.name, "expr": expr})
    shift = "din" if in_bits == 1 else f"{{harness_in[{in_bits - 2}:0], din}}"
    env = template_environment(TEMPLATES)
    return env.get_template("harness.sv.j2").render(
        file_name=f"{HARNESS}.sv", template="harness.sv.j2", version=__version__,
        config_name=config_name, config_hash=config_hash, module=module, harness=HARNESS,
        what=what, inputs=inputs, outputs=outputs, in_bits=in_bits, out_bits=out_bits,
        shift=shift, params=params, ports=exprs, levels=xor_levels(out_bits))
