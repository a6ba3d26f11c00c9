"""The evaluation protocol: validation chooses, test reports, stability, disjoint seeds."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
from conftest import ROOT

import ddpg.cli
from ddpg.evaluate import (
    SOLVED_RATE,
    CheckpointResult,
    Score,
    choose_checkpoint,
    evaluate_run,
    seed_set,
    stability,
)
from ddpg.train import TrainConfig, Trainer, episode_seed
from generator.contract.errors import ConfigError

TINY = TrainConfig(task="A", episodes=5, warmup_steps=60, demo_episodes=1,
                   checkpoint_every=2, design=str(ROOT / "configs" / "arm_small.toml"))


def _result(episode: int, val: float, test: float, val_return: float = -50.0):
    return CheckpointResult(episode, Score(val, val_return, 20), Score(test, -50.0, 50))


def test_seed_sets_are_disjoint_from_each_other_and_from_training():
    val, test = seed_set("validation", 1000), seed_set("test", 1000)
    assert not set(val) & set(test)
    rng = np.random.default_rng(0)
    training = {episode_seed(int(s), int(e)) for s, e in rng.integers(0, 10**6, (5000, 2))}
    assert max(training) < 2**32 <= min(val) and max(val) < min(test)
    assert len(seed_set("test", 50)) == 50 and seed_set("test", 50).start == test.start


def test_validation_chooses_and_ties_go_to_return_then_the_earlier():
    results = [_result(100, 0.5, 1.0), _result(200, 0.9, 0.6, -40), _result(300, 0.9, 0.95, -30),
               _result(400, 0.9, 0.2, -30)]
    assert choose_checkpoint(results).episode == 300  # not 100, the test set's best
    assert choose_checkpoint(results[:2]).episode == 200


def test_stability_counts_the_checkpoints_after_the_first_test_success():
    results = [_result(e, 0, t) for e, t in
               [(100, 0.0), (200, 0.85), (300, 0.0), (400, 0.8), (500, 0.9), (600, 0.1)]]
    s = stability(results)
    assert (s.first_success, s.after, s.holding) == (200, 4, 2) and s.share == 0.5
    none = stability([_result(100, 1.0, 0.7)])
    assert none.first_success is None and none.share is None
    last = stability([_result(100, 0, 0.1), _result(200, 0, SOLVED_RATE)])
    assert (last.first_success, last.after, last.share) == (200, 0, None)


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    run = tmp_path_factory.mktemp("eval") / "run"
    Trainer(TINY, run).train(progress=False)
    return run


def test_protocol_on_a_tiny_run(tiny_run):
    s = evaluate_run(tiny_run, validation_starts=3, test_starts=4)
    # checkpoints every 2 episodes and the final policy (episode 5) as a checkpoint too
    assert [c["episode"] for c in s["checkpoints"]] == [2, 4, 5]
    assert s["final_checkpoint"] == 5 and s["distribution"] == "wide"
    by_ep = {c["episode"]: c for c in s["checkpoints"]}
    chosen = by_ep[s["chosen_checkpoint"]]
    assert s["chosen_test_success"] == chosen["test"]["success_rate"]
    assert s["solved"] == (s["chosen_test_success"] >= SOLVED_RATE)
    assert s["final_test_success"] == by_ep[5]["test"]["success_rate"]
    assert s["best_validation_success"] == max(c["validation"]["success_rate"]
                                               for c in s["checkpoints"])
    assert all(c["validation"]["starts"] == 3 and c["test"]["starts"] == 4
               for c in s["checkpoints"])
    assert s["environment"]["packages"]["mujoco"]
    assert json.loads((tiny_run / "evaluation.json").read_text()) == s
    # the same run scores the same on every evaluation
    assert evaluate_run(tiny_run, validation_starts=3, test_starts=4, write=False) == s


def test_evaluate_cli_prints_the_protocol_table(tiny_run, tmp_path, capsys):
    run = tmp_path / "one"
    shutil.copytree(tiny_run, run)
    for name in ("ep00002.npz", "ep00004.npz"):  # one checkpoint keeps 50 test starts quick
        (run / "checkpoints" / name).unlink()
    assert ddpg.cli.main(["evaluate", str(run), "--validation", "2"]) == 0
    out = capsys.readouterr().out
    assert "its test success" in out and "paper's figure: best validation success" in out
    assert "| one | A | wide | fixed | 0 |" in out and "test: 50 starts" in out
    saved = json.loads((run / "evaluation.json").read_text())
    assert saved["test_seeds"][1] - saved["test_seeds"][0] == 50


def test_evaluate_cli_errors(tmp_path, tiny_run, capsys):
    def error(argv):
        assert ddpg.cli.main(argv) == 2
        err = capsys.readouterr().err
        assert "Traceback" not in err
        return err

    assert "at least 50 starts" in error(["evaluate", str(tiny_run), "--test", "49"])
    assert "is not a training run directory" in error(["evaluate", str(tmp_path / "none")])
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "train.json").write_text(json.dumps({"config": {"task": "A", "backend": "fixed",
                                                             "seed": 0}}))
    assert "has no checkpoints yet" in error(["evaluate", str(empty)])
    (empty / "train.json").write_text(json.dumps({"config": {
        "task": "A", "backend": "fixed", "seed": 0, "distribution": "huge"}}))
    assert "distribution 'huge'" in error(["evaluate", str(empty)])
    (empty / "train.json").write_text("{not json")
    assert "train.json is damaged" in error(["evaluate", str(empty)])


def test_a_run_from_before_the_distributions_is_evaluated_on_the_paper_tasks(tiny_run,
                                                                             tmp_path):
    run = tmp_path / "old"
    shutil.copytree(tiny_run, run)
    meta = json.loads((run / "train.json").read_text())
    del meta["config"]["distribution"]
    (run / "train.json").write_text(json.dumps(meta))
    s = evaluate_run(run, validation_starts=1, test_starts=1, write=False)
    assert s["distribution"] == "paper"


def test_a_test_on_the_real_proxy_arm_keeps_the_choice_on_the_training_arm(tiny_run, tmp_path,
                                                                          capsys):
    """--dynamics real-proxy: the validation starts (which choose the checkpoint) still run on
    the arm the run trained on, the test starts on the held-out arm, and the summary goes to
    evaluation-real-proxy.json beside the run's own evaluation."""
    nominal = evaluate_run(tiny_run, validation_starts=3, test_starts=4, write=False)
    proxy = evaluate_run(tiny_run, validation_starts=3, test_starts=4, write=False,
                         dynamics="real-proxy")
    assert proxy["dynamics"] == "nominal" and proxy["test_dynamics"] == "real-proxy"
    assert [c["validation"] for c in proxy["checkpoints"]] == \
        [c["validation"] for c in nominal["checkpoints"]]
    assert proxy["chosen_checkpoint"] == nominal["chosen_checkpoint"]
    assert [c["test"]["mean_return"] for c in proxy["checkpoints"]] != \
        [c["test"]["mean_return"] for c in nominal["checkpoints"]]
    run = tmp_path / "p"
    shutil.copytree(tiny_run, run)
    for name in ("ep00002.npz", "ep00004.npz"):
        (run / "checkpoints" / name).unlink()
    before = (run / "evaluation.json").read_text() if (run / "evaluation.json").exists() else None
    assert ddpg.cli.main(["evaluate", str(run), "--validation", "2",
                          "--dynamics", "real-proxy"]) == 0
    assert "trained nominal, tested real-proxy" in capsys.readouterr().out
    saved = json.loads((run / "evaluation-real-proxy.json").read_text())
    assert saved["test_dynamics"] == "real-proxy"
    after = (run / "evaluation.json").read_text() if (run / "evaluation.json").exists() else None
    assert after == before
    with pytest.raises(ConfigError, match="unknown dynamics"):
        evaluate_run(tiny_run, dynamics="moon", write=False)
