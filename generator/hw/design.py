"""A design: a spec elaborated into the plan the hardware is built from.

:func:`elaborate` is the one step from a spec to hardware: it resolves ``k = "auto"``
(one search) and builds the plan (once). Everything downstream -- emitters, cycle model,
manifest, report, cosimulation -- takes the :class:`Design` instead of redoing either.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from generator.contract.spec import DesignSpec, load_spec

from .autok import Choice, choose_k, with_k
from .plan import Plan, build_plan

TOP = "pechain_top"  # the top module of a generated design, after its module prefix


def module_name(spec: DesignSpec, base: str) -> str:
    """The generated module ``base`` (``grad_store``, ``pechain_top``) of ``spec``'s design:
    its name with the design's ``hardware.module_prefix`` in front."""
    return spec.hardware.module_prefix + base


@dataclass(frozen=True)
class Design:
    spec: DesignSpec  # every pass's K explicit (k = "auto" resolved into k_pass)
    plan: Plan
    choice: Choice | None = None  # the auto-K search, when the config asked for one
    top: str = TOP  # module_name(spec, TOP)


def elaborate(spec: DesignSpec) -> Design:
    """The design of ``spec``: K chosen when the config says ``k = "auto"``, the plan built."""
    choice = None
    if spec.hardware.k_auto:
        choice = choose_k(spec)
        spec = with_k(spec, choice.k)
    return Design(spec, build_plan(spec), choice, module_name(spec, TOP))


def load_config(path: str | Path) -> Design:
    """A design config read and validated completely, once: the spec's own rules
    (:func:`generator.contract.spec.load_spec`) and the hardware's (``k_pass`` names and
    limits, the device, the DSP budget, batch >= 2), by elaborating it. Every command that
    takes a config goes through here, so ``inputs``, ``golden`` and ``generate`` agree on
    what is valid."""
    return elaborate(load_spec(path))
