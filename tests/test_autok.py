"""k = "auto": K per pass chosen within a DSP budget, and every way to ask for it wrongly."""

from __future__ import annotations

import copy
import math

import pytest
from conftest import BASE, PAPER, assert_cli_error, run_python

from generator.contract.errors import ConfigError
from generator.contract.spec import build_spec, load_spec
from generator.hw.autok import choose_k
from generator.hw.cycles import compute_cycles
from generator.hw.design import elaborate
from generator.hw.devices import DEVICES, FAMILIES, dsp_estimate
from generator.hw.plan import build_plan


def _hw(**hw):
    raw = copy.deepcopy(BASE)
    raw["hardware"] = hw
    return raw


def _paper(**hw):
    import tomllib

    raw = tomllib.loads(PAPER.read_text())
    raw["hardware"] = {k: v for k, v in raw["hardware"].items() if k != "k"} | hw
    return raw


BAD = [
    ("no budget", _hw(k="auto"), "needs a DSP budget"),
    ("bad k string", _hw(k="fast"), "'hardware.k' must be a positive integer or \"auto\""),
    ("unknown device", _hw(k="auto", device="stratix-ix"), "'hardware.device' = 'stratix-ix' "
     "is not a known device; allowed: stratix-v-5sgsd8, xc7vx690t, cyclonev-5csxc6"),
    ("empty device", _hw(k="auto", device=""), "'hardware.device' must be a non-empty string"),
    ("zero budget", _hw(k="auto", dsp_budget=0), "'hardware.dsp_budget' must be a positive"),
    ("float budget", _hw(k="auto", dsp_budget=10.5), "'hardware.dsp_budget' must be a positive"),
    ("budget without auto", _hw(k=2, dsp_budget=100), "'hardware.dsp_budget' is only used with "
     "k = \"auto\""),
    ("device without auto", _hw(device="xc7vx690t"), "'hardware.device' is only used with"),
    ("auto and k_pass", _hw(k="auto", dsp_budget=100, k_pass={"actor_fwd1": 2}),
     "'hardware.k_pass' cannot be combined with k = \"auto\""),
    ("budget too small", _hw(k="auto", dsp_budget=3), "'hardware.dsp_budget' = 3 "
     "(variable-precision DSP blocks of stratix-v) cannot hold even K = 1 in every pass: that "
     "needs 80 (40 multipliers x 2 per 32x32 multiply on stratix-v)"),
]


@pytest.mark.parametrize("raw,message", [(r, m) for _, r, m in BAD], ids=[i for i, _, _ in BAD])
def test_bad_auto_k_is_one_clear_error(raw, message):
    with pytest.raises(ConfigError) as err:
        elaborate(build_spec(raw))
    assert message in str(err.value)


def test_paper_does_not_fit_the_small_cyclone_v():
    with pytest.raises(ConfigError, match=r"'hardware.device' = 'cyclonev-5csxc6' \(112 "
                                          r"variable-precision DSP blocks\) cannot hold even"):
        elaborate(build_spec(_paper(k="auto", device="cyclonev-5csxc6")))


def test_cli_exits_2_on_a_bad_device(tmp_path):
    text = PAPER.read_text().replace("k = 6", 'k = "auto"\ndevice = "virtex-9"')
    (tmp_path / "c.toml").write_text(text)
    proc = run_python("-m", "generator", "generate", str(tmp_path / "c.toml"),
                      "--out", str(tmp_path / "o"), timeout=120)
    assert_cli_error(proc, "'hardware.device' = 'virtex-9' is not a known device")


@pytest.mark.parametrize("device", ["stratix-v-5sgsd8", "xc7vx690t"])
def test_paper_on_a_device_fits_and_beats_the_balanced_choice(device):
    design = elaborate(build_spec(_paper(k="auto", device=device)))
    spec, plan = design.spec, design.plan
    dev = DEVICES[device]
    assert spec.hardware.k_auto and dict(spec.hardware.k_pass) == {p.name: p.k
                                                                    for p in plan.passes}
    used = dsp_estimate(plan, dev.family)
    assert used <= dev.dsp
    choice = choose_k(spec)
    assert choice.dsp == used and choice.compute == compute_cycles(plan)
    # the balanced design (same cycles per sample everywhere) also fits, and is not faster
    g = choice.balanced_groups
    balanced = build_spec(_paper(k=1, k_pass={p.name: math.ceil(p.length / g)
                                              for p in plan.passes}))
    bplan = build_plan(balanced)
    assert dsp_estimate(bplan, dev.family) <= dev.dsp
    assert compute_cycles(plan) <= compute_cycles(bplan)
    # one more cycle per sample less in every pass would not fit
    finer = {p.name: math.ceil(p.length / (g - 1)) for p in plan.passes}
    assert dsp_estimate(build_plan(build_spec(_paper(k=1, k_pass=finer))), dev.family) > dev.dsp
    # the ideal for the budget bounds what any choice can reach
    per = FAMILIES[dev.family].per_multiplier(32)
    assert choice.compute >= plan.multiplications_per_job / (dev.dsp / per)


def test_stratix_v_choice_of_the_paper():
    """The numbers docs/hardware-report.md quotes."""
    spec = build_spec(_paper(k="auto", device="stratix-v-5sgsd8"))
    c = choose_k(spec)
    assert (c.dsp, c.compute, c.balanced_groups) == (1946, 210, 18)
    assert c.k == {"critic_fwd1": 6, "critic_bwd1": 6, "actor_fwd1": 6, "through_bwd1": 6,
                   "actor_bwd1": 7}


def test_a_larger_budget_never_gives_more_cycles():
    cycles = [choose_k(build_spec(_hw(k="auto", dsp_budget=b))).compute
              for b in (80, 100, 150, 250, 500)]
    assert cycles == sorted(cycles, reverse=True) and cycles[0] > cycles[-1]


def test_auto_spec_round_trips_through_its_dict():
    spec = load_spec(PAPER)
    assert "device" not in spec.to_dict()["hardware"]  # old configs keep their hash
    auto = build_spec(_paper(k="auto", dsp_budget=1500))
    d = auto.to_dict()
    assert d["hardware"]["k"] == "auto" and d["hardware"]["dsp_budget"] == 1500
    raw = {"name": d["name"], "network": {k: d[k] for k in ("state_size", "action_size", "batch",
                                                           "actor_hidden", "critic_hidden")},
           "numeric": d["numeric"], "hardware": d["hardware"]}
    assert build_spec(raw) == auto
