"""Stable-Baselines3 TD3 on the arm tasks, scored by the evaluation protocol (Table I's SB3 rows).

A baseline, not a test: ``make sb3-table`` installs the pinned Stable-Baselines3 and the CPU
build of torch (``make sb3``) and runs this. Three variants, each for ``--episodes`` episodes
(2,000 by default, 50 steps each at most) on the task's start distribution (``wide``):

* ``plain``: TD3 on the flat env as it is offered (its default reward), nothing else.
* ``aids``: the same TD3 with the project's learning aids as reusable parts, as ``ddpg train``
  uses them: the scripted-prefix curriculum (:class:`arm.curriculum.ScriptedPrefix` with the
  training defaults), the scripted demonstrations put into the replay buffer first
  (:func:`arm.demonstrations.scripted_transitions`, as many episodes as ``ddpg train``), and
  the action stored as executed (``info["executed_action"]``: the magnet's +-1 and the
  prefix's scripted actions), by a replay buffer that reads it from ``infos``.
* ``her``: TD3 + hindsight experience replay (``future`` goals, 4 per transition) on the
  goal-conditioned env with its sparse reward.

Training episode ``i`` starts from env seed :func:`ddpg.train.episode_seed` ``(seed, i)``, the
seeds ``ddpg train`` uses, so the training starts are the same and disjoint from the
protocol's validation and test starts. Every ``--checkpoint-every`` episodes the deterministic
policy is scored on the validation and the test starts (:mod:`ddpg.evaluate`); the run's
summary and its Table I row are those of ``python -m ddpg evaluate`` (the validation set
chooses the checkpoint, the test set reports it). SB3's hyper-parameters are its defaults
for TD3 but the network (one hidden layer of 108, the paper's width), 1,000 random steps
before learning (``ddpg train``'s warm-up) and Gaussian action noise of 0.1; torch runs on
one thread. Wall-clock figures exclude the scoring.

    python -m bench.sb3_baseline --task A --variant plain --seed 0 --out runs/sb3
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

import arm
from arm.curriculum import ScriptedPrefix
from arm.demonstrations import scripted_transitions
from arm.tasks import DEFAULT_DISTRIBUTION, DISTRIBUTION_NAMES, TASK_NAMES
from ddpg.evaluate import (
    SOLVED_RATE,
    TEST_STARTS,
    VALIDATION_STARTS,
    CheckpointResult,
    choose_checkpoint,
    score_policy,
    seed_set,
    stability,
    table,
)
from ddpg.provenance import environment_record
from ddpg.train import TrainConfig, episode_seed
from generator.contract.errors import ConfigError
from generator.contract.files import atomic_write_text

VARIANTS = ("plain", "aids", "her")
NET_ARCH = [108]
ACTION_NOISE = 0.1


def _sb3() -> Any:
    try:
        import stable_baselines3
        import torch
    except ImportError as err:
        raise ConfigError(f"the SB3 baseline needs Stable-Baselines3 and torch ({err}): run "
                          "make sb3 first (the pinned versions, CPU torch)") from None
    return stable_baselines3, torch


def with_episode_seeds(env: Any, run_seed: int) -> Any:
    """``env`` resetting its episode ``i`` with ``episode_seed(run_seed, i)`` whatever seed the
    caller gives (SB3 seeds only the first reset)."""
    import gymnasium as gym

    class EpisodeSeeds(gym.Wrapper):
        def __init__(self, inner: gym.Env) -> None:
            super().__init__(inner)
            self.episode = 0

        def reset(self, *, seed: int | None = None,
                  options: dict[str, Any] | None = None) -> Any:
            s = episode_seed(run_seed, self.episode)
            self.episode += 1
            return self.env.reset(seed=s, options=options)

    return EpisodeSeeds(env)


def _executed_buffer(base: type) -> type:
    """A replay buffer class that stores ``infos[i]["executed_action"]`` as the action."""

    class ExecutedActionBuffer(base):  # type: ignore[misc, valid-type]
        def add(self, obs, next_obs, action, reward, done, infos):  # noqa: ANN001, ANN202
            executed = np.asarray([info.get("executed_action", a)
                                   for info, a in zip(infos, action, strict=True)],
                                  dtype=np.float32).reshape(np.shape(action))
            super().add(obs, next_obs, executed, reward, done, infos)

    return ExecutedActionBuffer


def make_model(variant: str, task: str, distribution: str, seed: int) -> Any:
    """The TD3 model of a variant, its env wrapped and (``aids``) its buffer seeded."""
    sb3, torch = _sb3()
    from stable_baselines3 import TD3
    from stable_baselines3.common.buffers import ReplayBuffer
    from stable_baselines3.common.noise import NormalActionNoise

    torch.set_num_threads(1)
    defaults = TrainConfig()
    goal = variant == "her"
    env = arm.make_env(task, goal_conditioned=goal, distribution=distribution,
                       **({"reward_type": "sparse"} if goal else {}))
    if variant == "aids":
        env = ScriptedPrefix(env, defaults.curriculum(), seed=seed)
    env = with_episode_seeds(env, seed)
    n = env.action_space.shape[0]
    kwargs: dict[str, Any] = {
        "policy_kwargs": {"net_arch": NET_ARCH},
        "learning_starts": defaults.warmup_steps,
        "action_noise": NormalActionNoise(np.zeros(n), ACTION_NOISE * np.ones(n)),
        "buffer_size": defaults.buffer_size, "seed": seed, "device": "cpu", "verbose": 0,
    }
    if goal:
        from stable_baselines3 import HerReplayBuffer
        kwargs["replay_buffer_class"] = HerReplayBuffer
        kwargs["replay_buffer_kwargs"] = {"n_sampled_goal": 4,
                                          "goal_selection_strategy": "future"}
        model = TD3("MultiInputPolicy", env, **kwargs)
    else:
        if variant == "aids":
            kwargs["replay_buffer_class"] = _executed_buffer(ReplayBuffer)
        model = TD3("MlpPolicy", env, **kwargs)
    if variant == "aids":
        plain = arm.make_env(task, distribution=distribution)
        seeds = [episode_seed(seed + 7_777_777, i) for i in range(defaults.demo_episodes)]
        for t in scripted_transitions(plain, seeds):
            model.replay_buffer.add(np.asarray(t.obs)[None], np.asarray(t.next_obs)[None],
                                    np.asarray(t.executed, dtype=np.float32)[None],
                                    np.array([t.reward]), np.array([t.terminated]), [{}])
        plain.close()
    # no log folder: SB3's default logger makes an empty SB3-<date> folder in the system's
    # temporary directory at every learn()
    from stable_baselines3.common.logger import Logger

    model.set_logger(Logger(folder=None, output_formats=[]))
    return model


def run(variant: str, task: str, seed: int, episodes: int, checkpoint_every: int,
        out: Path, distribution: str = DEFAULT_DISTRIBUTION,
        validation_starts: int = VALIDATION_STARTS, test_starts: int = TEST_STARTS,
        progress: bool = True) -> dict:
    """Train one variant and score it every ``checkpoint_every`` episodes; the protocol's
    summary, also written to ``out/<run>.json`` and ``out/<run>.md``."""
    if variant not in VARIANTS:
        raise ConfigError(f"variant must be one of {', '.join(VARIANTS)}, got {variant!r}")
    if task not in TASK_NAMES:
        raise ConfigError(f"task must be one of {', '.join(TASK_NAMES)}, got {task!r}")
    if episodes < 1 or checkpoint_every < 1:
        raise ConfigError("--episodes and --checkpoint-every must be whole numbers >= 1")
    _sb3()
    from stable_baselines3.common.callbacks import BaseCallback

    name = f"{task}-sb3-{variant}-s{seed}"
    val_seeds, tst_seeds = seed_set("validation", validation_starts), seed_set("test", test_starts)
    model = make_model(variant, task, distribution, seed)
    results: list[CheckpointResult] = []
    wall: dict[int, float] = {}
    goal = variant == "her"

    def act(obs: Any) -> np.ndarray:
        return model.predict(obs, deterministic=True)[0]

    class Scores(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.episodes, self.train_s, self.t0 = 0, 0.0, time.perf_counter()

        def _on_step(self) -> bool:
            self.episodes += int(np.sum(self.locals["dones"]))
            if self.episodes and self.episodes % checkpoint_every == 0 and \
                    self.episodes not in wall:
                self.train_s += time.perf_counter() - self.t0
                wall[self.episodes] = round(self.train_s, 3)
                v = score_policy(task, distribution, act, val_seeds, goal_conditioned=goal)
                t = score_policy(task, distribution, act, tst_seeds, goal_conditioned=goal)
                results.append(CheckpointResult(self.episodes, v, t))
                if progress:
                    print(f"  {name}: episode {self.episodes}: validation "
                          f"{v.success_rate:.0%}, test {t.success_rate:.0%} "
                          f"({self.train_s:.0f} s training)", flush=True)
                self.t0 = time.perf_counter()
            return self.episodes < episodes

    model.learn(total_timesteps=episodes * 10_000, callback=Scores())
    if not results:
        raise ConfigError(f"{name}: no checkpoint was scored (episodes {episodes} < "
                          f"checkpoint every {checkpoint_every})")
    chosen, final, stable = choose_checkpoint(results), results[-1], stability(results)
    summary = {
        "run": name, "task": task, "distribution": distribution, "backend": f"sb3-{variant}",
        "dynamics": "nominal", "test_dynamics": "nominal",
        "seed": seed, "solved": chosen.test.success_rate >= SOLVED_RATE,
        "chosen_checkpoint": chosen.episode,
        "chosen_validation_success": chosen.validation.success_rate,
        "chosen_test_success": chosen.test.success_rate,
        "wall_s_to_chosen": wall.get(chosen.episode),
        "final_checkpoint": final.episode, "final_test_success": final.test.success_rate,
        "first_test_success_checkpoint": stable.first_success, "stability": stable.share,
        "stability_holding": stable.holding, "stability_after": stable.after,
        "best_validation_success": max(r.validation.success_rate for r in results),
        "episodes_trained": episodes, "wall_s_total": wall.get(final.episode),
        "validation_seeds": [val_seeds.start, val_seeds.stop],
        "test_seeds": [tst_seeds.start, tst_seeds.stop], "solved_rate": SOLVED_RATE,
        "checkpoints": [{"episode": r.episode,
                         "validation": {"success_rate": r.validation.success_rate,
                                        "mean_return": r.validation.mean_return,
                                        "starts": r.validation.starts},
                         "test": {"success_rate": r.test.success_rate,
                                  "mean_return": r.test.mean_return,
                                  "starts": r.test.starts}} for r in results],
        "settings": {"net_arch": NET_ARCH, "action_noise": ACTION_NOISE,
                     "learning_starts": TrainConfig().warmup_steps,
                     "buffer_size": TrainConfig().buffer_size},
        "environment": environment_record(),
    }
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / f"{name}.json", json.dumps(summary, indent=2) + "\n")
    atomic_write_text(out / f"{name}.md", table([summary]))
    return summary


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.sb3_baseline", description=__doc__
                                .split("\n\n")[0])
    p.add_argument("--task", default="A", type=str.upper, choices=TASK_NAMES)
    p.add_argument("--variant", default="plain", choices=VARIANTS)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--episodes", type=int, default=2000)
    p.add_argument("--checkpoint-every", type=int, default=100)
    p.add_argument("--distribution", default=DEFAULT_DISTRIBUTION, choices=DISTRIBUTION_NAMES)
    p.add_argument("--out", default="runs/sb3", help="folder of the runs' summaries")
    args = p.parse_args(argv)
    try:
        s = run(args.variant, args.task, args.seed, args.episodes, args.checkpoint_every,
                Path(args.out), args.distribution)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(table([s]), end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
