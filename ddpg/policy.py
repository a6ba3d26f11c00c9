"""A trained actor as a policy: noise-free, with the arithmetic of the backend it was trained with.

:func:`load_actor_policy` is the DDPG trainer's checkpoint loader for the arm
(``python -m arm.render TASK --policy CKPT``): it is registered in the entry point group
``pechain.policies`` (:data:`arm.policy.LOADER_GROUP`) under the name ``ddpg``.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from arm.env import ACTION_SIZE
from arm.observation import OBS_SIZE

from .backends import FixedBackend, FloatBackend
from .checkpoint import load_checkpoint
from .nets import Net


def policy_for(backend: str, spec, actor: Net) -> Callable[[np.ndarray], np.ndarray]:
    """``obs -> action`` of ``actor``: float for the ``float`` backend, the fixed-point policy
    (what the robot's controller runs) for ``fixed`` and ``rtl``."""
    impl = FloatBackend(spec) if backend == FloatBackend.name else FixedBackend(spec)
    return lambda obs: impl.act(actor, np.asarray(obs, dtype=np.float64)[None, :])[0]


def load_actor_policy(path: str | Path) -> Callable[[np.ndarray], np.ndarray]:
    """Load a DDPG actor checkpoint as an ``obs -> action`` callable for the arm.

    Raises:
        ValueError: if ``path`` is not an actor checkpoint (a
            ``generator.contract.errors.ConfigError``) or
            its actor does not fit the arm's observation and action sizes.
    """
    ckpt = load_checkpoint(path)
    if ckpt.spec.state_size != OBS_SIZE or ckpt.spec.action_size != ACTION_SIZE:
        raise ValueError(
            f"checkpoint {str(path)!r} has an actor for {ckpt.spec.state_size} observations and "
            f"{ckpt.spec.action_size} actions; this environment has {OBS_SIZE} and {ACTION_SIZE}"
        )
    return policy_for(ckpt.backend, ckpt.spec, ckpt.actor)
