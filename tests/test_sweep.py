"""python -m ddpg sweep / report: a grid of runs on a local Ray, skipped when finished,
resumed when interrupted, a failed run reported beside the others; the aggregation."""

from __future__ import annotations

import json
from dataclasses import asdict, replace
from pathlib import Path

import pytest
from conftest import ROOT, assert_cli_error, run_python

from ddpg.report import collect, table, write_report
from ddpg.sweep import STATUS, Grid, expand, finished, run_one, sweep
from ddpg.train import TrainConfig, Trainer
from generator.contract.errors import ConfigError

# Tiny runs: one demonstration episode, two training episodes (inside the warm-up, so no
# update), a checkpoint after each, one validation and one test start per checkpoint.
TINY = {"episodes": 2, "demo_episodes": 1, "checkpoint_every": 1}
PAPER = str(ROOT / "configs" / "paper.toml")


def _grid(**kw) -> Grid:
    return Grid(**{"tasks": ("A",), "seeds": (0, 1), "designs": (PAPER,), "fixed": dict(TINY),
                   "validation": 1, "test": 1, **kw})


def _direct_hash(tmp: Path, **cfg) -> str:
    t = Trainer(TrainConfig(**{**TINY, "design": PAPER, **cfg}), tmp)
    t.train(progress=False)
    return t.parameter_hash()


def test_a_sweep_runs_on_local_ray_skips_finished_runs_and_reports_a_failed_one(tmp_path):
    out = tmp_path / "sweep"
    out.mkdir()
    (out / "A-fixed-s2").write_text("a file where the run's directory should be\n")
    lines: list[str] = []
    status = sweep(_grid(seeds=(0, 1, 2)), out, cpus=2, report=lines.append)
    assert status["A-fixed-s0"]["status"] == status["A-fixed-s1"]["status"] == "done"
    assert status["A-fixed-s2"]["status"] == "failed"
    assert "A-fixed-s2" in status["A-fixed-s2"]["error"]
    assert any("FAILED" in line and "A-fixed-s2" in line for line in lines)
    assert any(line.startswith("[3/3 done, 0 running, 1 failed") for line in lines)
    # each run is an ordinary run directory, trained exactly as ddpg train trains it
    assert status["A-fixed-s1"]["parameter_sha256"] == _direct_hash(tmp_path / "direct", seed=1)
    for s in (0, 1):
        assert (out / f"A-fixed-s{s}" / "evaluation.json").is_file()
    recorded = json.loads((out / STATUS).read_text())
    assert [r["status"] for r in recorded] == ["done", "done", "failed"]

    # re-issued with the failure mended: the finished runs are skipped, untouched
    (out / "A-fixed-s2").unlink()
    before = {s: (out / f"A-fixed-s{s}" / "evaluation.json").stat().st_mtime_ns for s in (0, 1)}
    lines.clear()
    status = sweep(_grid(seeds=(0, 1, 2)), out, cpus=2, report=lines.append)
    assert [status[f"A-fixed-s{s}"]["status"] for s in range(3)] == ["skipped", "skipped", "done"]
    assert lines[0].endswith("3 runs, 2 finished before, 1 to run")
    assert before == {s: (out / f"A-fixed-s{s}" / "evaluation.json").stat().st_mtime_ns
                      for s in (0, 1)}


def test_an_interrupted_run_resumes_bit_exactly(tmp_path):
    grid = _grid(seeds=(0,))
    (run,) = expand(grid)
    d = run.directory(tmp_path)
    # interrupted after one of its two episodes (a resumed run may be given more episodes)
    Trainer(replace(run.config, episodes=1), d, design_text=run.design_text).train(progress=False)
    assert not finished(run, tmp_path, grid)
    result = run_one(run.name, asdict(run.config), run.design_text, str(d), 1, 1)
    assert result["status"] == "done"
    assert finished(run, tmp_path, grid)
    assert result["parameter_sha256"] == _direct_hash(tmp_path / "straight", seed=0)
    # evaluated on other starts than the grid asks for: not finished
    assert not finished(run, tmp_path, replace(grid, test=2))


def test_the_grid_names_its_runs_and_refuses_what_it_cannot_run(tmp_path):
    runs = expand(_grid(seeds=(0,), backends=("fixed", "float"),
                        axes=(("actor_lr", (1e-4, 3e-5)),)))
    assert [r.name for r in runs] == ["A-fixed-actor_lr=0.0001-s0", "A-float-actor_lr=0.0001-s0",
                                      "A-fixed-actor_lr=3e-05-s0", "A-float-actor_lr=3e-05-s0"]
    assert runs[3].config.actor_lr == 3e-5 and runs[3].config.backend == "float"
    two = expand(_grid(seeds=(0,), designs=(PAPER, str(ROOT / "configs" / "arm_small.toml"))))
    assert [r.name for r in two] == ["A-fixed-paper-s0", "A-fixed-arm_small-s0"]
    with pytest.raises(ConfigError, match="not a setting to sweep over"):
        expand(_grid(axes=(("seed", (1, 2)),)))
    with pytest.raises(ConfigError, match="the sweep's axes set it"):
        expand(_grid(fixed={**TINY, "task": "B"}))
    with pytest.raises(ConfigError, match="gamma"):
        expand(_grid(axes=(("gamma", (0.95, 1.5)),)))
    odd = tmp_path / "my design.toml"
    odd.write_text((ROOT / "configs" / "paper.toml").read_text())
    with pytest.raises(ConfigError, match="makes no run directory name"):
        expand(_grid(designs=(PAPER, str(odd))))
    with pytest.raises(ConfigError, match="cannot read design config"):
        expand(_grid(designs=(str(tmp_path / "missing.toml"),)))


def _fake_run(root: Path, name: str, task: str, seed: int, solved_at: list[float],
              chosen: int, wall: float, **cfg) -> None:
    d = root / name
    d.mkdir(parents=True)
    config = {**asdict(TrainConfig()), "task": task, "seed": seed, **cfg}
    design_toml = (ROOT / config["design"]).read_text()
    (d / "train.json").write_text(json.dumps({"config": config, "design_toml": design_toml}))
    tests = solved_at
    first = next((i for i, x in enumerate(tests) if x >= 0.8), None)
    after = tests[first + 1:] if first is not None else []
    summary = {
        "solved": tests[chosen] >= 0.8, "chosen_checkpoint": 100 * (chosen + 1),
        "chosen_test_success": tests[chosen], "final_test_success": tests[-1],
        "stability": (sum(x >= 0.8 for x in after) / len(after)) if after else None,
        "wall_s_to_chosen": wall,
        "checkpoints": [{"episode": 100 * (i + 1), "validation": {"success_rate": x},
                         "test": {"success_rate": x}} for i, x in enumerate(tests)]}
    (d / "evaluation.json").write_text(json.dumps(summary))


def test_the_report_aggregates_seeds_per_agent(tmp_path):
    _fake_run(tmp_path, "A-fixed-s0", "A", 0, [0.0, 0.9, 0.9, 0.5], 1, 10.0)
    _fake_run(tmp_path, "A-fixed-s1", "A", 1, [0.0, 0.2, 0.6, 0.4], 2, 30.0)
    _fake_run(tmp_path, "A-fixed-s2", "A", 2, [0.8, 0.0, 1.0, 1.0], 3, 20.0)
    _fake_run(tmp_path, "A-fixed-lr-s0", "A", 0, [0.1, 0.2, 0.3, 0.4], 0, 5.0, actor_lr=3e-5)
    (tmp_path / "not-a-run").mkdir()
    runs = collect(tmp_path)
    assert [r.run for r in runs] == ["A-fixed-lr-s0", "A-fixed-s0", "A-fixed-s1", "A-fixed-s2"]
    rows = table(runs).splitlines()[2:]
    # the defaults' row: 2 of 3 solved; chosen test success 90%, 60%, 100%: mean 83%,
    # sd 21%; final 50%, 40%, 100% (median 50%); stability 50% (s0: 1 of 2) and 67% (s2: 2
    # of 3), median 58%; episodes to chosen 200, 300, 400; wall 10, 30, 20 s
    assert rows[1] == ("| A | fixed | paper | defaults | 2 / 3 | 83% ± 21% (60%-100%) | 50% | "
                       "58% | 300 [250-350] | 20 [15-25] | 0, 1, 2 |")
    assert rows[0].startswith("| A | fixed | paper | actor_lr=3e-05 | 0 / 1 | 10% (10%-10%) |")
    path, text = write_report(tmp_path)
    assert path == tmp_path / "report.md" and path.read_text() == text
    assert (tmp_path / "curves-A.png").stat().st_size > 1000
    with pytest.raises(ConfigError, match="holds no evaluated runs"):
        write_report(tmp_path / "not-a-run")


def test_a_sweep_over_number_formats_reports_the_hardware_beside_the_learning(tmp_path):
    q32, q16 = "configs/precision/q8_24.toml", "configs/precision/q4_12.toml"
    _fake_run(tmp_path, "A-fixed-q8_24-s0", "A", 0, [0.0, 0.9], 1, 10.0, design=q32)
    _fake_run(tmp_path, "A-fixed-q8_24-s1", "A", 1, [0.9, 1.0], 1, 10.0, design=q32)
    _fake_run(tmp_path, "A-fixed-q4_12-s0", "A", 0, [0.0, 0.5], 1, 10.0, design=q16)
    _fake_run(tmp_path, "A-fixed-q4_12-s1", "A", 1, [0.0, 0.1], 0, 10.0, design=q16)
    _fake_run(tmp_path, "A-fixed-q4_12_nearest-reward_scale=0.125-s0", "A", 0, [0.5, 0.8], 1,
              10.0, design="configs/precision/q4_12_nearest.toml", reward_scale=0.125)
    _, text = write_report(tmp_path)
    section = text[text.index("## Number formats"):]
    rows = [line for line in section.splitlines() if line.startswith("| Q")]
    # k = "auto" for the 5SGSD8 (1,963 blocks): a 32-bit product costs 2 Stratix-V DSP
    # blocks (4 DSP48E1), a 16-bit one half a block (1 DSP48E1), so the 16-bit design holds
    # four times the multipliers and its compute is 76 cycles against 210
    assert rows[0].startswith("| Q8.24 | 32 | q8_24 | critic_fwd1=6, critic_bwd1=6, actor_fwd1=6, "
                              "through_bwd1=6, actor_bwd1=7 (auto for stratix-v-5sgsd8) | 973 "
                              "| 4 / 2 | 3892 | 1946 | 210 | 1.05 |")
    assert rows[1].startswith("| Q4.12 | 16 | q4_12 | critic_fwd1=22, critic_bwd1=22, "
                              "actor_fwd1=27, through_bwd1=27, actor_bwd1=27 (auto for "
                              "stratix-v-5sgsd8) | 3879 | 1 / 0.5 | 3879 | 1940 | 76 | 0.38 |")
    # learning per format: Q8.24 2 of 2 solved (90%, 100%), Q4.12 0 of 2 (50%, 0%)
    assert "| Q8.24 | A | fixed | defaults | 2 / 2 | 95% (90%-100%) | 200 |" in rows
    assert "| Q4.12 | A | fixed | defaults | 0 / 2 | 25% (0%-50%) | 150 |" in rows
    # rounding and the agent's settings are columns of their own
    assert "| Q4.12 nearest | A | fixed | reward_scale=0.125 | 1 / 1 | 80% (80%-80%) | 200 |" \
        in rows
    for plot in ("precision-success.png", "precision-speed.png"):
        assert (tmp_path / plot).stat().st_size > 1000
    # one format only: no precision section
    one = tmp_path / "one"
    _fake_run(one, "A-fixed-s0", "A", 0, [0.0, 0.9], 1, 10.0)
    assert "## Number formats" not in write_report(one)[1]


@pytest.mark.parametrize(("args", "message"), [
    (["--tasks", "A-G"], "unknown task 'G'"),
    (["--seeds", "4-1"], "runs backwards"),
    (["--seeds", "x"], "seeds 'x'"),
    (["--backends", "fixed,gpu"], "unknown backend 'gpu'"),
    (["--grid", "actor_lr=x,1"], "--grid 'actor_lr=x,1': 'x' is not a valid actor_lr"),
    (["--grid", "seed=1,2"], "--grid seed: not a setting to sweep over"),
    (["--set", "nope=1"], "--set 'nope=1'"),
    (["--test", "10"], "at least 50"),
    (["--cpus", "2", "--address", "auto"], "not allowed with argument"),
])
def test_sweep_command_line_errors(tmp_path, args, message):
    proc = run_python("-m", "ddpg", "sweep", str(tmp_path / "s"), *args, timeout=60)
    assert_cli_error(proc, message)
    assert not (tmp_path / "s").exists()


def test_report_command_line_errors(tmp_path):
    assert_cli_error(run_python("-m", "ddpg", "report", str(tmp_path / "none"), timeout=60),
                     "is not a directory")
    assert_cli_error(run_python("-m", "ddpg", "report", str(tmp_path), timeout=60),
                     "holds no evaluated runs")
