"""ddpg/train.py trains with the arm's reusable learning aids: its demonstrations are
:func:`arm.demonstrations.scripted_transitions`, its prefixes :class:`arm.curriculum.ScriptedPrefix`
with :class:`arm.curriculum.PrefixCurriculum`, its stored magnet command the env's
``info["executed_action"]``."""

from __future__ import annotations

import numpy as np

import arm
from arm.curriculum import PrefixCurriculum, ScriptedPrefix
from arm.demonstrations import scripted_transitions
from ddpg.replay import ReplayBuffer
from ddpg.train import TrainConfig, Trainer, episode_seed

CFG = TrainConfig(task="A", episodes=4, warmup_steps=60, demo_episodes=2, checkpoint_every=4,
                  guide_start=1.0, guide_end=1.0)


def test_the_trainer_is_built_from_the_parts(tmp_path) -> None:
    trainer = Trainer(CFG, tmp_path / "r")
    assert isinstance(trainer.env, ScriptedPrefix)
    assert trainer.curriculum == PrefixCurriculum(1.0, 1.0, CFG.guide_decay_episodes,
                                                  CFG.guide_max_steps)
    assert [trainer.guide_steps()] == [CFG.curriculum().prefix_steps(CFG.seed, 0)]


def test_the_demonstrations_any_buffer_gets_are_the_trainers(tmp_path) -> None:
    trainer = Trainer(CFG, tmp_path / "r")
    trainer.add_demonstrations()
    other = ReplayBuffer(1000, arm.OBS_SIZE, arm.ACTION_SIZE)
    for t in scripted_transitions(arm.make_env("A"), trainer.demonstration_seeds()):
        other.add(t.obs, t.executed, t.reward, t.next_obs, t.terminated)
    assert other.size == trainer.buffer.size > 0
    for key, value in other.state().items():
        np.testing.assert_array_equal(value, trainer.buffer.state()[key])


def test_guided_steps_store_the_executed_action(tmp_path) -> None:
    trainer = Trainer(CFG, tmp_path / "r")
    trainer._t0 = 0.0
    row = trainer.run_episode()
    assert row["guided"] >= 1
    n = trainer.buffer.size
    # the first stored transitions are the scripted controller's, replayed on a fresh env
    reference = ScriptedPrefix(arm.make_env("A"))
    obs, _ = reference.reset(seed=episode_seed(CFG.seed, 0),
                             options={"prefix_steps": row["guided"]})
    for i in range(row["guided"]):
        np.testing.assert_array_equal(trainer.buffer.s[i], obs)
        obs, r, _, _, info = reference.step(np.zeros(arm.ACTION_SIZE))
        np.testing.assert_array_equal(trainer.buffer.a[i], info["executed_action"])
        assert trainer.buffer.r[i] == r
    assert n >= row["guided"]
