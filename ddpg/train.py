"""The training loop: episodes on the arm, one kernel call per environment step.

A run directory holds everything about one run::

    train.json          the training config, seed, task, backend and design TOML, the
                        installation it ran with (versions, BLAS) and, once trained, the
                        sha256 of the final parameters
    metrics.jsonl       one line per finished episode
    checkpoints/        the actor every ``checkpoint_every`` episodes and at the end
                        (epNNNNN.npz)
    state.npz           everything needed to resume (networks, Adam, replay, RNGs)
    learning_curve.png  return and success rate against episodes

The defaults are the tuned settings of docs/training.md: scripted demonstrations in the buffer,
a curriculum of scripted prefixes (the policy takes over mid-task), the magnet command stored as
executed (+-1), and discount 0.95. The three aids are the arm's reusable parts
(:mod:`arm.demonstrations`, the :class:`arm.curriculum.ScriptedPrefix` wrapper, the env's
``info["executed_action"]``; docs/training.md, *Learning aids as reusable parts*).

Resuming restores ``state.npz`` (written at every checkpoint) and drops the
metrics of any episode after it, so a run killed mid-way and resumed replays the
lost episodes exactly and ends with the same parameters as one that never stopped.
"""

from __future__ import annotations

import json
import math
import sys
import time
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import arm
from arm.curriculum import PREFIX_OPTION, PrefixCurriculum, ScriptedPrefix
from arm.demonstrations import scripted_transitions
from arm.dynamics import DYNAMICS_NAMES
from arm.env import ACTION_SIZE
from arm.scripted import ScriptedController
from arm.tasks import DEFAULT_DISTRIBUTION, DISTRIBUTION_NAMES, TASK_NAMES, get_task
from generator.contract.errors import ConfigError
from generator.contract.files import atomic_path, atomic_write_text, exclusive_lock
from generator.contract.spec import DesignSpec, load_spec, spec_from_text
from generator.hw.design import elaborate

from .agent import DDPG, AgentConfig
from .backends import check_backend, make_backend
from .checkpoint import CHECKPOINT_DIR, save_checkpoint
from .provenance import environment_record, parameter_hash, single_threaded
from .replay import ReplayBuffer
from .state import load_state, save_state

META = "train.json"
METRICS = "metrics.jsonl"
STATE = "state.npz"
LOCK = "train.lock"  # held (fcntl) by the process training in the run directory

# Every setting's allowed range: (kind, low, high, low inclusive). Counts are whole numbers,
# rates and scales finite numbers.
_RANGES: dict[str, tuple[str, float, float, bool]] = {
    "episodes": ("int", 1, math.inf, True),
    "seed": ("int", 0, math.inf, True),
    "warmup_steps": ("int", 0, math.inf, True),
    "demo_episodes": ("int", 0, math.inf, True),
    "guide_start": ("float", 0.0, 1.0, True),
    "guide_end": ("float", 0.0, 1.0, True),
    "guide_decay_episodes": ("int", 0, math.inf, True),
    "guide_max_steps": ("int", 0, math.inf, True),
    "buffer_size": ("int", 1, math.inf, True),
    "noise_start": ("float", 0.0, math.inf, True),
    "noise_end": ("float", 0.0, math.inf, True),
    "noise_decay_episodes": ("int", 0, math.inf, True),
    "checkpoint_every": ("int", 1, math.inf, True),
    "gamma": ("float", 0.0, 1.0, False),
    "tau": ("float", 0.0, 1.0, False),
    "actor_lr": ("float", 0.0, math.inf, False),
    "critic_lr": ("float", 0.0, math.inf, False),
    "max_grad_norm": ("float", 0.0, math.inf, False),
    "reward_scale": ("float", 0.0, math.inf, False),
}


def _range_text(kind: str, lo: float, hi: float, closed: bool) -> str:
    what = "a whole number" if kind == "int" else "a finite number"
    if hi == math.inf:
        return f"{what} {'>=' if closed else '>'} {lo:g}"
    if kind == "float" and not closed and hi == 1.0:
        return f"{what} in (0, 1)" if lo == 0 else f"{what} in ({lo:g}, 1)"
    return f"{what} in [{lo:g}, {hi:g}]"


@dataclass(frozen=True)
class TrainConfig:
    """Everything that decides a run's outcome besides the design and the seed."""

    task: str = "A"
    backend: str = "fixed"
    episodes: int = 2000
    seed: int = 0
    design: str = "configs/paper.toml"
    distribution: str = DEFAULT_DISTRIBUTION  # where episodes start and end (arm.tasks)
    dynamics: str = "nominal"  # the arm: nominal, or randomized each episode (arm.dynamics)
    warmup_steps: int = 1000  # uniform random actions before learning starts
    demo_episodes: int = 50  # scripted-controller episodes put in the replay buffer first
    binary_magnet: bool = True  # store the magnet command as executed, -1 or +1
    guide_start: float = 0.5  # probability that an episode starts with a scripted prefix ...
    guide_end: float = 0.3
    guide_decay_episodes: int = 1600  # ... linearly decayed over this many episodes
    guide_max_steps: int = 40  # a guided prefix lasts 1..guide_max_steps steps (uniform)
    buffer_size: int = 100_000
    noise_start: float = 0.3  # Gaussian exploration noise, linearly decayed ...
    noise_end: float = 0.1
    noise_decay_episodes: int = 1000  # ... over this many episodes
    checkpoint_every: int = 100
    gamma: float = AgentConfig.gamma
    tau: float = AgentConfig.tau
    actor_lr: float = AgentConfig.actor_lr
    critic_lr: float = AgentConfig.critic_lr
    max_grad_norm: float | None = 1.0  # each network's gradient norm, clipped (host Adam)
    # the rewards the agent learns from, scaled (the critic's values scale with them: a
    # narrow number format needs them inside its range, docs/precision.md); the returns
    # and successes reported are the environment's
    reward_scale: float = 1.0

    def curriculum(self) -> PrefixCurriculum:
        """The scripted-prefix curriculum of the ``guide_*`` settings."""
        return PrefixCurriculum(self.guide_start, self.guide_end, self.guide_decay_episodes,
                                self.guide_max_steps)

    def agent_config(self) -> AgentConfig:
        names = {f.name for f in fields(AgentConfig)}
        return AgentConfig(**{k: v for k, v in asdict(self).items() if k in names})

    def validate(self) -> None:
        """A ConfigError naming the first setting outside its range (see :data:`_RANGES`)."""
        if self.task not in TASK_NAMES:
            raise ConfigError(
                f"unknown task {self.task!r}; choose one of: {', '.join(TASK_NAMES)}"
            )
        if self.distribution not in DISTRIBUTION_NAMES:
            raise ConfigError(f"unknown distribution {self.distribution!r}; choose one of: "
                              f"{', '.join(DISTRIBUTION_NAMES)}")
        if self.dynamics not in TRAIN_DYNAMICS:
            held = (" (the real-proxy arm is held out: no training run sees it)"
                    if self.dynamics in DYNAMICS_NAMES else "")
            raise ConfigError(f"unknown training dynamics {self.dynamics!r}{held}; choose one "
                              f"of: {', '.join(TRAIN_DYNAMICS)}")
        check_backend(self.backend)
        if not isinstance(self.design, str) or not self.design:
            raise ConfigError(f"'design' must be a config file path, got {self.design!r}")
        if not isinstance(self.binary_magnet, bool):
            raise ConfigError(f"'binary_magnet' must be true or false, got {self.binary_magnet!r}")
        for name, (kind, lo, hi, closed) in _RANGES.items():
            value = getattr(self, name)
            if name == "max_grad_norm" and value is None:
                continue
            is_int = isinstance(value, int) and not isinstance(value, bool)
            ok = is_int if kind == "int" else (is_int or isinstance(value, float))
            if ok:
                ok = math.isfinite(value) and (lo <= value if closed else lo < value) and \
                    value <= hi and not (name == "gamma" and value == 1.0)
            if not ok:
                allowed = _range_text(kind, lo, hi, closed)
                if name == "tau":
                    allowed = "a finite number in (0, 1]"
                if name == "max_grad_norm":
                    allowed += " or none"
                raise ConfigError(f"'{name}' must be {allowed}, got {value!r}")


def episode_seed(seed: int, episode: int) -> int:
    """The environment seed of one episode: independent of how the run was interrupted."""
    return int(np.random.SeedSequence([seed, episode]).generate_state(1)[0])


#: Settings added after runs were first recorded, with the value those runs had.
ADDED_SETTINGS: dict[str, Any] = {"dynamics": "nominal", "reward_scale": 1.0}
#: The dynamics a run may train on (arm.dynamics; the real-proxy arm is only evaluated on).
TRAIN_DYNAMICS = ("nominal", "randomized")


def saved_config(config: dict[str, Any]) -> dict[str, Any]:
    """A run's recorded settings, with those it predates at the value it had."""
    return {**ADDED_SETTINGS, **config}


def make_env(task: str, **kwargs: Any) -> gym.Env:
    """The arm environment without Gymnasium's checking wrappers (the loop is well-behaved)."""
    return arm.make_env(task, **kwargs)


def _read_design(path: str) -> tuple[str, DesignSpec]:
    """The design config's text (recorded in the run) and its spec (:func:`load_spec`)."""
    p = Path(path)
    spec = load_spec(p)  # (its messages: not found, a directory, not UTF-8, malformed TOML)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise ConfigError(f"cannot read design config {p}: {err}") from None
    return text, spec


class Trainer:
    def __init__(self, cfg: TrainConfig, run_dir: str | Path, design_text: str | None = None):
        if isinstance(cfg.task, str):  # task letters are case-insensitive, as in arm
            try:
                cfg = replace(cfg, task=get_task(cfg.task).name)
            except ValueError:
                pass  # validate() names the allowed tasks
        cfg.validate()
        self.cfg = cfg
        self.run_dir = Path(run_dir)
        if design_text is None:
            design_text, self.spec = _read_design(cfg.design)
        else:
            self.spec = spec_from_text(design_text, source=cfg.design)
        elaborate(self.spec)  # the hardware rules too, as for every config
        self.design_text = design_text
        self._scripted = ScriptedController()
        # The plain env makes the demonstrations; the wrapped one runs the training episodes,
        # each with the scripted prefix guide_steps() draws (both use the one controller).
        self.base_env = make_env(cfg.task, distribution=cfg.distribution,
                                 dynamics=cfg.dynamics)
        self.env = ScriptedPrefix(self.base_env, controller=self._scripted)
        self.curriculum = cfg.curriculum()
        obs_size = self.env.observation_space.shape[0]
        if obs_size != self.spec.state_size:
            raise ConfigError(
                f"design {cfg.design} has state_size {self.spec.state_size} but the arm's "
                f"observation has {obs_size} values"
            )
        if self.spec.action_size != ACTION_SIZE:
            raise ConfigError(
                f"design {cfg.design} has action_size {self.spec.action_size} but the arm "
                f"takes {ACTION_SIZE} actions"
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
        self._meta_now: dict[str, Any] = {}  # train.json as prepare() wrote it

    # --- persistence ---------------------------------------------------------------------

    def _meta(self) -> dict[str, Any]:
        return {"config": asdict(self.cfg), "design_toml": self.design_text,
                "environment": environment_record()}

    def parameter_hash(self) -> str:
        """sha256 of all four networks (:func:`ddpg.provenance.parameter_hash`)."""
        a = self.agent
        return parameter_hash({"actor": a.actor, "critic": a.critic, "actor_t": a.actor_t,
                               "critic_t": a.critic_t})

    def prepare(self) -> None:
        """Create the run directory, or resume it if it holds this very run.

        Everything is checked before anything is written: a damaged ``train.json``,
        ``state.npz`` or ``metrics.jsonl``, settings that disagree with the saved run, or
        fewer ``--episodes`` than the run has already trained are ConfigErrors that leave the
        directory as it was. A missing ``checkpoints/`` is created again."""
        run = self.run_dir
        if run.exists() and not run.is_dir():
            raise ConfigError(f"--run-dir {run} exists and is not a directory")
        meta_path = run / META
        old = None
        if meta_path.exists():
            old = self._read_meta(meta_path)
            same = {k: v for k, v in saved_config(old["config"]).items() if k != "episodes"}
            new = {k: v for k, v in asdict(self.cfg).items() if k != "episodes"}
            if same != new or old["design_toml"] != self.design_text:
                diff = sorted(k for k in set(new) | set(same) if same.get(k) != new.get(k))
                told = ", ".join(f"{k}: saved {same.get(k)!r}, given {new.get(k)!r}"
                                 for k in diff) or "the design config's text"
                raise ConfigError(
                    f"{run} holds a different run (differs in: {', '.join(diff) or 'design'}; "
                    f"{told}); resume it with its own settings or choose another --run-dir"
                )
            if (run / STATE).exists():
                self._resume()
            else:
                self._truncate_metrics(0)
        elif (run / STATE).exists():
            raise ConfigError(f"{run} holds {STATE} but no {META} (the record of the run's "
                              f"settings); restore {META} or choose another --run-dir")
        try:
            (run / CHECKPOINT_DIR).mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise ConfigError(f"cannot create {run / CHECKPOINT_DIR}: {err}") from None
        meta = self._meta()
        if old is not None:
            meta = _resumed_meta(old, meta)
        self._meta_now = meta
        atomic_write_text(meta_path, json.dumps(meta, indent=2) + "\n")

    def _read_meta(self, path: Path) -> dict[str, Any]:
        damaged = ("; it records the run's settings: restore it or choose another "
                   "--run-dir")
        try:
            old = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, ValueError) as err:
            raise ConfigError(f"{path} is damaged ({err}){damaged}") from None
        if not isinstance(old, dict) or not isinstance(old.get("config"), dict) or \
                not isinstance(old.get("design_toml"), str):
            raise ConfigError(f"{path} is damaged (no 'config' table and 'design_toml' "
                              f"text){damaged}")
        return old

    def _rng_state(self, rng: np.random.Generator) -> str:
        return json.dumps(rng.bit_generator.state)

    def _save(self) -> None:
        save_state(self.run_dir / STATE, {
            "agent": self.agent.state(),
            "buffer": self.buffer.state(),
            "noise_rng": self._rng_state(self.noise_rng),
            "sample_rng": self._rng_state(self.sample_rng),
            "episode": self.episode, "steps": self.steps, "updates": self.updates,
            "elapsed": self.elapsed + (time.perf_counter() - self._t0),
        })

    def _resume(self) -> None:
        path = self.run_dir / STATE
        st = load_state(path, "resume state")
        try:
            episode, steps, updates = (int(st[k]) for k in ("episode", "steps", "updates"))
            elapsed = float(st["elapsed"])
            noise = json.loads(st["noise_rng"])
            sample = json.loads(st["sample_rng"])
            if episode < 0:
                raise ValueError(f"episode {episode}")
            if episode > self.cfg.episodes:
                raise ConfigError(
                    f"{self.run_dir} has already trained {episode} episodes; --episodes "
                    f"{self.cfg.episodes} is fewer: give --episodes {episode} or more, or "
                    "choose another --run-dir")
            nets = ("actor", "critic", "actor_t", "critic_t")
            fresh = self.agent.state()
            if any(_shapes(st["agent"][k]) != _shapes(fresh[k]) for k in nets):
                raise ValueError("its networks do not have this design's shapes")
            buf, cap = st["buffer"], self.buffer.capacity
            n = len(buf["r"])
            if n > cap or any(len(buf[k]) != n for k in ("s", "a", "s2", "done")) or \
                    buf["s"].shape[1:] != self.buffer.s.shape[1:] or \
                    buf["a"].shape[1:] != self.buffer.a.shape[1:]:
                raise ValueError(f"its replay buffer does not fit this run's ({cap} rows)")
            self.agent.load_state(st["agent"])
            self.buffer.load_state(buf)
            self.noise_rng.bit_generator.state = noise
            self.sample_rng.bit_generator.state = sample
        except ConfigError:
            raise
        except (KeyError, TypeError, ValueError, AttributeError, IndexError) as err:
            raise ConfigError(f"resume state {path} is damaged or from another design "
                              f"({type(err).__name__}: {err}); remove it to start the run "
                              "again, or choose another --run-dir") from None
        self._truncate_metrics(episode, check=True)  # the last step: it rewrites the file
        self.episode, self.steps, self.updates = episode, steps, updates
        self.elapsed = elapsed

    def _truncate_metrics(self, episodes: int, check: bool = False) -> None:
        """Keep the metrics of the first ``episodes`` episodes (a resumed run replays the
        rest). With ``check``, those rows must all be there, in order; a last line cut off
        by a kill is dropped."""
        path = self.run_dir / METRICS
        if not path.exists():
            if check and episodes:
                raise ConfigError(f"{path} is missing, but {STATE} is after episode "
                                  f"{episodes}; restore it or choose another --run-dir")
            return
        keep = []
        for number, line in _metric_lines(path):
            if number < 0:  # a last line cut off by a kill: that episode is replayed
                continue
            row = _metric_row(path, number, line)
            if row["episode"] < episodes:
                if check and row["episode"] != len(keep):
                    raise ConfigError(
                        f"{path} line {number}: episode {row['episode']}, expected "
                        f"{len(keep)} (rows out of order or duplicated: another process may "
                        "have written it); restore it or choose another --run-dir")
                keep.append(line)
        if check and len(keep) != episodes:
            raise ConfigError(f"{path} holds {len(keep)} of the {episodes} episodes "
                              f"{STATE} has trained; restore it or choose another --run-dir")
        atomic_write_text(path, "".join(line + "\n" for line in keep))

    def save_checkpoint(self) -> Path:
        return save_checkpoint(self.run_dir, self.episode, self.agent.actor, self.design_text,
                               self.cfg.task, self.cfg.backend)

    # --- the loop ------------------------------------------------------------------------

    def noise_scale(self) -> float:
        c = self.cfg
        frac = min(1.0, self.episode / max(1, c.noise_decay_episodes))
        return c.noise_start + frac * (c.noise_end - c.noise_start)

    def stored_action(self, action: np.ndarray, executed: np.ndarray) -> np.ndarray:
        """What the replay buffer stores for a step: with ``binary_magnet`` the action as the
        arm executed it (the env's ``info["executed_action"]``), else as commanded.

        The magnet is on/off (``action[MAGNET_ACTION] > 0``), so every magnet command of one
        sign has the same effect; with ``binary_magnet`` the buffer records it as exactly -1 or
        +1.  The critic then learns Q only at the two commands the arm really has and
        interpolates between them, which gives the actor a gradient towards the better magnet
        state from anywhere in (-1, 1) instead of only next to the threshold."""
        return executed if self.cfg.binary_magnet else action

    def guide_steps(self) -> int:
        """How many first steps of this episode the scripted controller drives (0: none).

        A curriculum over the task's phases: the policy takes over from states along the
        scripted trajectory (holding the cylinder, above the target, ...) that exploration
        from the start would rarely reach.  Drawn from the episode's own seed, so resuming
        replays it exactly."""
        return self.curriculum.prefix_steps(self.cfg.seed, self.episode)

    def run_episode(self) -> dict[str, Any]:
        c = self.cfg
        guided = self.guide_steps()
        obs, _ = self.env.reset(seed=episode_seed(c.seed, self.episode),
                                options={PREFIX_OPTION: guided})
        total, success, info = 0.0, False, {}
        sigma = self.noise_scale()
        t_updates = 0.0
        n_updates = 0
        while True:
            action: np.ndarray | None
            if self.env.guiding:
                action = None  # the wrapper executes the scripted controller's action
            elif self.steps < c.warmup_steps:
                action = self.noise_rng.uniform(-1.0, 1.0, self.spec.action_size)
            else:
                action = self.agent.act(obs) + sigma * self.noise_rng.normal(
                    size=self.spec.action_size)
                action = np.clip(action, -1.0, 1.0)
            obs2, reward, terminated, truncated, info = self.env.step(action)
            executed = info["executed_action"]
            if action is None:  # scripted: its magnet command is +-1, as executed
                action = executed
            self.buffer.add(obs, self.stored_action(action, executed), reward * c.reward_scale,
                            obs2, terminated)
            obs = obs2
            total += float(reward)
            self.steps += 1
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

    def demonstration_seeds(self) -> list[int]:
        return [episode_seed(self.cfg.seed + 7_777_777, i)
                for i in range(self.cfg.demo_episodes)]

    def add_demonstrations(self) -> None:
        """Seed the replay buffer with the scripted controller's episodes
        (:func:`arm.demonstrations.scripted_transitions`; host-side only: the kernel's
        gradients are unchanged, only what they are computed on)."""
        for t in scripted_transitions(self.base_env, self.demonstration_seeds(),
                                      self._scripted):
            self.buffer.add(t.obs, self.stored_action(t.action, t.executed),
                            t.reward * self.cfg.reward_scale, t.next_obs, t.terminated)

    def train(self, progress: bool = True) -> None:
        """Train (or resume) to ``cfg.episodes`` in the run directory, which is locked for the
        whole time: a second process gets a ConfigError."""
        try:
            self.run_dir.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise ConfigError(f"cannot create the run directory {self.run_dir}: {err}") from None
        with exclusive_lock(self.run_dir / LOCK, f"run directory {self.run_dir}"), \
                single_threaded():
            self._train(progress)

    def _train(self, progress: bool) -> None:
        self._t0 = time.perf_counter()
        self.prepare()
        if self.episode == 0 and self.buffer.size == 0:
            self.add_demonstrations()
        try:
            metrics = (self.run_dir / METRICS).open("a", encoding="utf-8")
        except OSError as err:
            raise ConfigError(f"cannot write {self.run_dir / METRICS}: {err}") from None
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
                    self.save_checkpoint()  # (checkpoints/ is created again if removed)
                    self._save()
            if not (self.run_dir / STATE).exists() or self.episode % \
                    self.cfg.checkpoint_every:
                self.save_checkpoint()  # the final policy is always a checkpoint
                self._save()
        finally:
            metrics.close()
            if bar is not None:
                bar.close()
        meta = {**self._meta_now, "result": {"episodes": self.episode, "updates": self.updates,
                                             "parameter_sha256": self.parameter_hash()}}
        atomic_write_text(self.run_dir / META, json.dumps(meta, indent=2) + "\n")
        plot_learning_curve(self.run_dir)


def _resumed_meta(old: dict[str, Any], new: dict[str, Any]) -> dict[str, Any]:
    """``train.json`` of a resumed run: the installation it started with stays recorded; a
    different one resuming it is added to ``resumed_environments`` (with a warning: the run
    is then no longer bit-exact with a straight run in either installation)."""
    meta = dict(new)
    first = old.get("environment")
    if not isinstance(first, dict):  # a run from before the installation was recorded
        return meta
    meta["environment"] = first
    resumed = list(old.get("resumed_environments", []))
    if new["environment"] != first and new["environment"] not in resumed:
        resumed.append(new["environment"])
        changed = sorted(k for k in set(first) | set(new["environment"])
                         if first.get(k) != new["environment"].get(k))
        print(f"warning: resuming a run that started in another installation (differs in: "
              f"{', '.join(changed)}); it will not match a straight run bit for bit",
              file=sys.stderr)
    if resumed:
        meta["resumed_environments"] = resumed
    return meta


def _shapes(tree: Any) -> Any:
    """The structure of nested state with every array replaced by its shape and dtype kind."""
    if isinstance(tree, dict):
        return {k: _shapes(v) for k, v in tree.items()}
    if isinstance(tree, list | tuple):
        return [_shapes(v) for v in tree]
    if isinstance(tree, np.ndarray):
        return ("array", tree.shape, tree.dtype.kind)
    return type(tree).__name__


def _metric_lines(path: Path) -> list[tuple[int, str]]:
    """(line number, text) of every non-empty line of a metrics file; a last line without
    its newline that is not valid JSON (cut off by a kill) gets the number -1."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise ConfigError(f"cannot read {path}: {err}") from None
    lines = text.split("\n")
    out = []
    for i, line in enumerate(lines):
        if not line.strip():
            continue
        cut = i == len(lines) - 1  # no newline after it
        if cut:
            try:
                json.loads(line)
            except ValueError:
                out.append((-1, line))
                continue
        out.append((i + 1, line))
    return out


def _metric_row(path: Path, number: int, line: str) -> dict[str, Any]:
    try:
        row = json.loads(line)
    except ValueError:
        row = None
    if not isinstance(row, dict) or not isinstance(row.get("episode"), int) or \
            row["episode"] < 0:
        raise ConfigError(f"{path} line {number} is not a metrics row (a JSON object with "
                          "an 'episode' number); the file is damaged")
    return row


def read_metrics(run_dir: str | Path) -> list[dict[str, Any]]:
    """The metrics rows of a run (a last line cut off by a kill is left out); a damaged file
    is a ConfigError naming the line."""
    path = Path(run_dir) / METRICS
    if not path.exists():
        return []
    return [_metric_row(path, n, line) for n, line in _metric_lines(path) if n >= 0]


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
    with atomic_path(out) as tmp:
        fig.savefig(tmp, dpi=100)
    plt.close(fig)
    return out
