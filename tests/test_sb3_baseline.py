"""The SB3 baseline's parts (bench/sb3_baseline.py): the executed action stored, the
demonstrations in the buffer, the run's episode seeds, and a short run scored by the
protocol. Marker sb3: make sb3 installs the pinned SB3 and CPU torch and runs these; make
test leaves them out, so they fail rather than skip where SB3 is missing."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import arm
from bench.sb3_baseline import _executed_buffer, make_model, run, with_episode_seeds
from ddpg.evaluate import choose_checkpoint
from ddpg.train import TrainConfig, episode_seed

pytestmark = pytest.mark.sb3


def test_the_buffer_stores_the_executed_action() -> None:
    from stable_baselines3.common.buffers import ReplayBuffer

    env = arm.make_env("A")
    buf = _executed_buffer(ReplayBuffer)(8, env.observation_space, env.action_space,
                                         device="cpu")
    obs = np.zeros((1, 23), dtype=np.float32)
    chosen = np.full((1, 5), 0.25, dtype=np.float32)
    executed = np.array([0.5, -0.5, 0.0, 0.1, -1.0], dtype=np.float32)
    buf.add(obs, obs, chosen, np.array([0.0]), np.array([False]),
            [{"executed_action": executed}])
    buf.add(obs, obs, chosen, np.array([0.0]), np.array([False]), [{}])  # none: as chosen
    np.testing.assert_array_equal(buf.actions[0, 0], executed)
    np.testing.assert_array_equal(buf.actions[1, 0], chosen[0])


def test_aids_put_the_demonstrations_in_the_buffer_and_store_executed_actions() -> None:
    model = make_model("aids", "A", "wide", seed=3)
    demos = model.replay_buffer.pos
    assert demos > TrainConfig().demo_episodes  # every step of the scripted episodes
    # the magnet's command of every stored demonstration step is as executed: +-1
    assert set(np.unique(model.replay_buffer.actions[:demos, 0, 4])) <= {-1.0, 1.0}
    model.learn(total_timesteps=60)
    assert model.replay_buffer.pos == demos + 60
    assert set(np.unique(model.replay_buffer.actions[demos:demos + 60, 0, 4])) <= {-1.0, 1.0}


def test_episodes_start_from_the_runs_seeds() -> None:
    env = with_episode_seeds(arm.make_env("B"), 5)
    ref = arm.make_env("B")
    for i in range(3):
        obs, _ = env.reset(seed=12345)  # the caller's seed is replaced
        want, _ = ref.reset(seed=episode_seed(5, i))
        np.testing.assert_array_equal(obs, want)


@pytest.mark.parametrize("variant", ["plain", "her"])
def test_a_short_run_is_scored_by_the_protocol(variant: str, tmp_path: Path) -> None:
    s = run(variant, "C", 0, episodes=24, checkpoint_every=12, out=tmp_path,
            validation_starts=2, test_starts=3, progress=False)
    assert [c["episode"] for c in s["checkpoints"]] == [12, 24]
    assert all(c["validation"]["starts"] == 2 and c["test"]["starts"] == 3
               for c in s["checkpoints"])
    assert s["backend"] == f"sb3-{variant}"
    assert (tmp_path / f"{s['run']}.md").read_text().count(s["run"]) == 1
    from ddpg.evaluate import CheckpointResult, Score
    results = [CheckpointResult(c["episode"], Score(**c["validation"]), Score(**c["test"]))
               for c in s["checkpoints"]]
    assert s["chosen_checkpoint"] == choose_checkpoint(results).episode
