"""The training loop: episodes on the arm, one kernel call per environment step.

A run directory holds everything about one run::

    train.json          the training config, seed, task, backend and design TOML
    metrics.jsonl       one line per finished episode
    checkpoints/        the actor every ``checkpoint_every`` episodes (epNNNNN.npz)
    state.npz           everything needed to resume (networks, Adam, replay, RNGs)
    learning_curve.png  return and success rate against episodes

The defaults are the tuned settings of docs/training.md: scripted demonstrations in the buffer,
a curriculum of scripted prefixes (the policy takes over mid-task), the magnet command stored as
executed (+-1), and discount 0.95.

Resuming restores ``state.npz`` (written at every checkpoint) and drops the
metrics of any episode after it, so a run killed mid-way and resumed replays the
lost episodes exactly and ends with the same parameters as one that never stopped.
"""

from __future__ import annotations

import json
import time
import tomllib
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import arm
from arm.env import MAGNET_ACTION
from arm.tasks import TASK_NAMES
from generator.contract.errors import ConfigError
from generator.contract.spec import DesignSpec, build_spec, load_spec

from .agent import DDPG, AgentConfig
from .backends import check_backend, make_backend
from .checkpoint import CHECKPOINT_DIR, save_checkpoint
from .replay import ReplayBuffer
from .state import load_state, save_state


@dataclass(frozen=True)
class TrainConfig:
    """Everything that decides a run's outcome besides the design and the seed."""

    task: str = "A"
    backend: str = "fixed"
    episodes: int = 2000
    seed: int = 0
    design: str = "configs/paper.toml"
    warmup_steps: int = 1000  # uniform random actions before learning starts
    demo_episodes: int = 20  # scripted-controller episodes put in the replay buffer first
    binary_magnet: bool = True  # store the magnet command as executed, -1 or +1
    guide_start: float = 0.5  # probability that an episode starts with a scripted prefix ...
    guide_end: float = 0.3
    guide_decay_episodes: int = 800  # ... linearly decayed over this many episodes
    guide_max_steps: int = 30  # a guided prefix lasts 1..guide_max_steps steps (uniform)
    buffer_size: int = 100_000
    noise_start: float = 0.3  # Gaussian exploration noise, linearly decayed ...
    noise_end: float = 0.1
    noise_decay_episodes: int = 1000  # ... over this many episodes
    checkpoint_every: int = 100
    gamma: float = AgentConfig.gamma
    tau: float = AgentConfig.tau
    actor_lr: float = AgentConfig.actor_lr
    critic_lr: float = AgentConfig.critic_lr
    max_grad_norm: float | None = AgentConfig.max_grad_norm

    def agent_config(self) -> AgentConfig:
        names = {f.name for f in fields(AgentConfig)}
        return AgentConfig(**{k: v for k, v in asdict(self).items() if k in names})

    def validate(self) -> None:
        if self.task not in TASK_NAMES:
            raise ConfigError(
                f"unknown task {self.task!r}; choose one of: {', '.join(TASK_NAMES)}"
            )
        check_backend(self.backend)
        for name in ("episodes", "buffer_size", "checkpoint_every"):
            if getattr(self, name) <= 0:
                raise ConfigError(f"'{name}' must be a positive integer, got {getattr(self, name)}")
        if not 0 < self.gamma < 1 or not 0 < self.tau <= 1:
            raise ConfigError("'gamma' must be in (0, 1) and 'tau' in (0, 1]")


def episode_seed(seed: int, episode: int) -> int:
    """The environment seed of one episode: independent of how the run was interrupted."""
    return int(np.random.SeedSequence([seed, episode]).generate_state(1)[0])


def make_env(task: str, **kwargs: Any) -> gym.Env:
    """The arm environment without Gymnasium's checking wrappers (the loop is well-behaved)."""
    return arm.make_env(task, **kwargs)


def _read_design(path: str) -> tuple[str, DesignSpec]:
    """The design config's text (recorded in the run) and its spec (:func:`load_spec`)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise ConfigError(f"cannot read design config {p}: {err}") from None
    return text, load_spec(p)


class Trainer:
    def __init__(self, cfg: TrainConfig, run_dir: str | Path, design_text: str | None = None):
        cfg.validate()
        self.cfg = cfg
        self.run_dir = Path(run_dir)
        if design_text is None:
            design_text, self.spec = _read_design(cfg.design)
        else:
            self.spec = build_spec(tomllib.loads(design_text), source=cfg.design)
        self.design_text = design_text
        self.env = make_env(cfg.task)
        obs_size = self.env.observation_space.shape[0]
        if obs_size != self.spec.state_size:
            raise ConfigError(
                f"design {cfg.design} has state_size {self.spec.state_size} but the arm's "
                f"observation has {obs_size} values"
            )
        self.backend = make_backend(cfg.backend, self.spec)
        rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, 1]))
        self.agent = DDPG(self.spec, self.backend, cfg.agent_config(), rng)
        self.buffer = ReplayBuffer(cfg.buffer_size, obs_size, self.spec.action_size)
        self.noise_rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, 2]))
        self.sample_rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, 3]))
        self.episode = 0  # episodes finished
        self.steps = 0
        self.updates = 0
        self.elapsed = 0.0  # training wall time before this process
        self._scripted = None

    # --- persistence ---------------------------------------------------------------------

    def _meta(self) -> dict[str, Any]:
        return {"config": asdict(self.cfg), "design_toml": self.design_text}

    def prepare(self) -> None:
        """Create the run directory, or resume it if it holds this very run."""
        meta_path = self.run_dir / "train.json"
        if meta_path.exists():
            old = json.loads(meta_path.read_text())
            same = {k: v for k, v in old["config"].items() if k != "episodes"}
            new = {k: v for k, v in asdict(self.cfg).items() if k != "episodes"}
            if same != new or old["design_toml"] != self.design_text:
                diff = sorted(k for k in new if same.get(k) != new[k]) or ["design"]
                raise ConfigError(
                    f"{self.run_dir} holds a different run (differs in: {', '.join(diff)}); "
                    "choose another --run-dir"
                )
            if (self.run_dir / "state.npz").exists():
                self._resume()
            else:
                self._truncate_metrics(0)
        else:
            (self.run_dir / CHECKPOINT_DIR).mkdir(parents=True, exist_ok=True)
        meta_path.write_text(json.dumps(self._meta(), indent=2) + "\n")

    def _rng_state(self, rng: np.random.Generator) -> str:
        return json.dumps(rng.bit_generator.state)

    def _save(self) -> None:
        save_state(self.run_dir / "state.npz", {
            "agent": self.agent.state(),
            "buffer": self.buffer.state(),
            "noise_rng": self._rng_state(self.noise_rng),
            "sample_rng": self._rng_state(self.sample_rng),
            "episode": self.episode, "steps": self.steps, "updates": self.updates,
            "elapsed": self.elapsed + (time.perf_counter() - self._t0),
        })

    def _resume(self) -> None:
        st = load_state(self.run_dir / "state.npz")
        self.agent.load_state(st["agent"])
        self.buffer.load_state(st["buffer"])
        self.noise_rng.bit_generator.state = json.loads(st["noise_rng"])
        self.sample_rng.bit_generator.state = json.loads(st["sample_rng"])
        self.episode, self.steps, self.updates = st["episode"], st["steps"], st["updates"]
        self.elapsed = st["elapsed"]
        self._truncate_metrics(self.episode)

    def _truncate_metrics(self, episodes: int) -> None:
        path = self.run_dir / "metrics.jsonl"
        if not path.exists():
            return
        keep = [line for line in path.read_text().splitlines()
                if line and json.loads(line)["episode"] < episodes]
        path.write_text("".join(line + "\n" for line in keep))

    def save_checkpoint(self) -> Path:
        return save_checkpoint(self.run_dir, self.episode, self.agent.actor, self.design_text,
                               self.cfg.task, self.cfg.backend)

    # --- the loop ------------------------------------------------------------------------

    def noise_scale(self) -> float:
        c = self.cfg
        frac = min(1.0, self.episode / max(1, c.noise_decay_episodes))
        return c.noise_start + frac * (c.noise_end - c.noise_start)

    def executed(self, action: np.ndarray) -> np.ndarray:
        """The action as the arm executes it, which is what the replay buffer stores.

        The magnet is on/off (``action[MAGNET_ACTION] > 0``), so every magnet command of one
        sign has the same effect; with ``binary_magnet`` the buffer records it as exactly -1 or
        +1.  The critic then learns Q only at the two commands the arm really has and
        interpolates between them, which gives the actor a gradient towards the better magnet
        state from anywhere in (-1, 1) instead of only next to the threshold."""
        if not self.cfg.binary_magnet:
            return action
        out = np.array(action, dtype=np.float64)
        out[MAGNET_ACTION] = 1.0 if out[MAGNET_ACTION] > 0.0 else -1.0
        return out

    def guide_probability(self) -> float:
        c = self.cfg
        frac = min(1.0, self.episode / max(1, c.guide_decay_episodes))
        return c.guide_start + frac * (c.guide_end - c.guide_start)

    def guide_steps(self) -> int:
        """How many first steps of this episode the scripted controller drives (0: none).

        A curriculum over the task's phases: the policy takes over from states along the
        scripted trajectory (holding the cylinder, above the target, ...) that exploration
        from the start would rarely reach.  Drawn from the episode's own seed, so resuming
        replays it exactly."""
        c = self.cfg
        rng = np.random.default_rng(np.random.SeedSequence([c.seed, 4, self.episode]))
        if c.guide_max_steps < 1 or rng.random() >= self.guide_probability():
            return 0
        return int(rng.integers(1, c.guide_max_steps + 1))

    def run_episode(self) -> dict[str, Any]:
        c = self.cfg
        obs, _ = self.env.reset(seed=episode_seed(c.seed, self.episode))
        total, success, info = 0.0, False, {}
        sigma = self.noise_scale()
        guided = self.guide_steps()
        if guided:
            controller = self.scripted()
            controller.reset()
        t_updates = 0.0
        n_updates = 0
        t_step = 0
        while True:
            if t_step < guided:
                action = np.clip(np.asarray(controller(obs), dtype=np.float64), -1.0, 1.0)
            elif self.steps < c.warmup_steps:
                action = self.noise_rng.uniform(-1.0, 1.0, self.spec.action_size)
            else:
                action = self.agent.act(obs) + sigma * self.noise_rng.normal(
                    size=self.spec.action_size)
                action = np.clip(action, -1.0, 1.0)
            obs2, reward, terminated, truncated, info = self.env.step(action)
            self.buffer.add(obs, self.executed(action), reward, obs2, terminated)
            obs = obs2
            total += float(reward)
            self.steps += 1
            t_step += 1
            if self.steps >= c.warmup_steps and self.buffer.size >= self.spec.batch:
                t = time.perf_counter()
                self.agent.update(self.buffer.sample(self.spec.batch, self.sample_rng))
                t_updates += time.perf_counter() - t
                n_updates += 1
            if terminated or truncated:
                success = bool(info.get("is_success", False))
                break
        self.updates += n_updates
        self.episode += 1
        return {
            "episode": self.episode - 1, "return": round(total, 6), "success": success,
            "guided": guided,
            "steps": self.steps, "updates": self.updates, "noise": round(sigma, 6),
            "updates_per_s": round(n_updates / t_updates, 1) if t_updates > 0 else None,
            "wall_s": round(self.elapsed + time.perf_counter() - self._t0, 3),
        }

    def scripted(self):
        """The scripted IK controller (demonstrations and guided prefixes), built once."""
        if self._scripted is None:
            from arm.scripted import ScriptedController

            self._scripted = ScriptedController()
        return self._scripted

    def add_demonstrations(self) -> None:
        """Seed the replay buffer with the scripted controller's episodes (host-side only:
        the kernel's gradients are unchanged, only what they are computed on)."""
        controller = self.scripted()
        for i in range(self.cfg.demo_episodes):
            obs, _ = self.env.reset(seed=episode_seed(self.cfg.seed + 7_777_777, i))
            controller.reset()
            while True:
                action = np.clip(np.asarray(controller(obs), dtype=np.float64), -1.0, 1.0)
                obs2, reward, terminated, truncated, _ = self.env.step(action)
                self.buffer.add(obs, self.executed(action), reward, obs2, terminated)
                obs = obs2
                if terminated or truncated:
                    break

    def train(self, progress: bool = True) -> None:
        self._t0 = time.perf_counter()
        self.prepare()
        if self.episode == 0 and self.buffer.size == 0:
            self.add_demonstrations()
        metrics = (self.run_dir / "metrics.jsonl").open("a")
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=self.cfg.episodes, initial=self.episode, unit="ep",
                       desc=f"{self.cfg.task}/{self.cfg.backend}")
        recent: list[bool] = []
        try:
            while self.episode < self.cfg.episodes:
                row = self.run_episode()
                metrics.write(json.dumps(row) + "\n")
                metrics.flush()
                if not row["guided"]:  # the bar's success rate: the policy's own episodes
                    recent = (recent + [row["success"]])[-20:]
                if bar is not None:
                    bar.update(1)
                    rate = float(np.mean(recent)) if recent else 0.0
                    bar.set_postfix(ret=f"{row['return']:.1f}", succ=f"{rate:.2f}",
                                    ups=row["updates_per_s"] or 0)
                if self.episode % self.cfg.checkpoint_every == 0:
                    self.save_checkpoint()
                    self._save()
            if not (self.run_dir / "state.npz").exists() or self.episode % \
                    self.cfg.checkpoint_every:
                self._save()
        finally:
            metrics.close()
            if bar is not None:
                bar.close()
        plot_learning_curve(self.run_dir)


def read_metrics(run_dir: str | Path) -> list[dict[str, Any]]:
    path = Path(run_dir) / "metrics.jsonl"
    return [json.loads(line) for line in path.read_text().splitlines() if line]


def plot_learning_curve(run_dir: str | Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = read_metrics(run_dir)
    out = Path(run_dir) / "learning_curve.png"
    if not rows:
        return out
    ep = np.array([r["episode"] for r in rows])
    ret = np.array([r["return"] for r in rows])
    succ = np.array([float(r["success"]) for r in rows])
    w = min(50, len(rows))
    kernel = np.ones(w) / w
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(ep, ret, lw=0.5, alpha=0.4, label="return")
    ax.plot(ep[w - 1:], np.convolve(ret, kernel, "valid"), label=f"return ({w}-ep mean)")
    ax.set_xlabel("episode")
    ax.set_ylabel("return")
    ax2 = ax.twinx()
    ax2.plot(ep[w - 1:], np.convolve(succ, kernel, "valid"), color="C2", label="success rate")
    ax2.set_ylim(0, 1)
    ax2.set_ylabel("success rate")
    ax.legend(loc="lower right", fontsize=8)
    ax.set_title(Path(run_dir).name)
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out
