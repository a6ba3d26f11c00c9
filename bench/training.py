"""Training to the first successful checkpoint: fixed, float and PyTorch, same seeds.

Every run is a ``ddpg.train.Trainer`` on task A with the default (tuned) settings and the
paper design -- same environment, replay buffer, demonstrations, curriculum, exploration
noise and seeds. ``fixed`` and ``float`` are the project's backends; ``torch`` is the same
Trainer with its agent replaced by :class:`bench.torch_ddpg.TorchAgent`, which starts from
the same initial networks and performs the same update (one snapshot, Adam, soft targets)
in PyTorch (float32). So only the learning math differs.

Every ``checkpoint_every`` episodes the current actor is evaluated exactly as
``python -m ddpg evaluate`` does on its validation set (``ddpg.evaluate.score_policy``: 20
seeded starts, noise-free; the fixed-point policy for ``fixed``); the run stops at the first
checkpoint with >= 80% successes, or after ``max_episodes`` (not the protocol's held-out
test set: docs/training.md, *Evaluation*). The wall-clock is the training time to
that checkpoint (demonstrations, episodes, updates), not the evaluations.
"""

from __future__ import annotations

import shutil
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from ddpg.evaluate import SOLVED_RATE, VALIDATION_STARTS, score_policy, seed_set
from ddpg.policy import policy_for
from ddpg.train import TrainConfig, Trainer

BACKENDS = ("fixed", "float", "torch")


def train_to_solve(backend: str, seed: int, root: Path, max_episodes: int,
                   checkpoint_every: int = 100, starts: int = VALIDATION_STARTS, task: str = "A",
                   overrides: dict[str, Any] | None = None,
                   torch_threads: int = 1) -> dict[str, Any]:
    cfg = TrainConfig(task=task, backend="float" if backend == "torch" else backend,
                      episodes=max_episodes, seed=seed, checkpoint_every=checkpoint_every)
    if overrides:
        cfg = replace(cfg, **overrides)
    run_dir = root / f"{task}-{backend}-s{seed}"
    shutil.rmtree(run_dir, ignore_errors=True)
    trainer = Trainer(cfg, run_dir)
    policy_backend = backend
    if backend == "torch":
        import torch

        from .torch_ddpg import TorchAgent

        torch.set_num_threads(torch_threads)
        trainer.agent = TorchAgent(trainer.agent)
        policy_backend = "float"  # the float64 actor with the real tanh = the torch actor
    t0 = time.perf_counter()
    trainer._t0 = t0  # run_episode's wall_s counts from here
    trainer.prepare()
    trainer.add_demonstrations()
    train_s = time.perf_counter() - t0
    eval_s = 0.0
    checkpoints: list[dict[str, Any]] = []
    solved_at = None
    while trainer.episode < max_episodes:
        t = time.perf_counter()
        trainer.run_episode()
        train_s += time.perf_counter() - t
        if trainer.episode % checkpoint_every == 0:
            t = time.perf_counter()
            score = score_policy(task, cfg.distribution, policy_for(
                policy_backend, trainer.spec, trainer.agent.actor), seed_set("validation", starts))
            rate, ret = score.success_rate, score.mean_return
            eval_s += time.perf_counter() - t
            checkpoints.append({"episode": trainer.episode, "success_rate": rate,
                                "mean_return": round(ret, 3), "train_s": round(train_s, 3)})
            if rate >= SOLVED_RATE:
                solved_at = checkpoints[-1]
                break
    close = getattr(trainer.backend, "close", None)
    if close is not None:
        close()
    trainer.env.close()
    return {
        "backend": backend, "seed": seed, "task": task, "solved": solved_at is not None,
        "episodes_to_solve": solved_at["episode"] if solved_at else None,
        "wall_s_to_solve": solved_at["train_s"] if solved_at else None,
        "episodes_trained": trainer.episode, "train_s": round(train_s, 3),
        "eval_s": round(eval_s, 3), "updates": trainer.updates,
        "updates_per_s": round(trainer.updates / train_s, 1) if train_s else None,
        "checkpoints": checkpoints, "max_episodes": max_episodes,
        "checkpoint_every": checkpoint_every, "starts": starts,
        "torch_threads": torch_threads if backend == "torch" else None,
    }


def summarise(runs: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per backend: solved count, median episodes and wall-clock over the solved seeds."""
    out: dict[str, dict[str, Any]] = {}
    for b in sorted({r["backend"] for r in runs}, key=BACKENDS.index):
        rs = [r for r in runs if r["backend"] == b]
        solved = [r for r in rs if r["solved"]]
        out[b] = {
            "seeds": [r["seed"] for r in rs], "solved": len(solved),
            "episodes_median": float(np.median([r["episodes_to_solve"] for r in solved]))
            if solved else None,
            "wall_s_median": float(np.median([r["wall_s_to_solve"] for r in solved]))
            if solved else None,
            "updates_per_s_median": float(np.median([r["updates_per_s"] for r in rs])),
        }
    return out
