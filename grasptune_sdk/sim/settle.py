"""Letting a spawned object come to rest, and remembering the settled state so every controller of a trial
starts from the same one without settling again.

An object whose centre of mass is off its geometric centre rocks or rolls for seconds after the spawn drop
(a shifted round object until its centre of mass is lowest; on a hard table with little rolling resistance
it keeps rocking): a fixed short settle would hand the grasp a moving object. So the settle damps the
object's free joint (time constant ``SETTLE_DAMPING_TAU_S``, as a hand placing it would) until it is at rest,
then removes the damping and lets it stand 0.2 s on its own: the episode starts from an object at rest in its
own equilibrium. The settled state is MuJoCo's full integration state, so a restored episode continues exactly
as a freshly settled one would.
"""

from __future__ import annotations

from collections import OrderedDict
from typing import Hashable

import mujoco
import numpy as np

from .scene import SceneIds

MIN_SETTLE_S = 0.4
CHECK_EVERY_STEPS = 25  # 50 ms
REST_LINEAR_M_S = 0.002
REST_ANGULAR_RAD_S = 0.02
SETTLE_DAMPING_TAU_S = 0.05
STAND_S = 0.2
_STATE = mujoco.mjtState.mjSTATE_INTEGRATION


def settle(m: mujoco.MjModel, d: mujoco.MjData, ids: SceneIds, max_s: float, min_s: float = MIN_SETTLE_S) -> float:
    """Step ``min_s``, then on until the object is at rest (checked every 50 ms) or ``max_s``; returns seconds.

    With ``max_s <= min_s`` this is a fixed, undamped ``min_s`` settle (the ideal world's 0.4 s).
    """
    steps = int(round(min_s / m.opt.timestep))
    if max_s <= min_s:
        for _ in range(steps):
            mujoco.mj_step(m, d)
        return steps * m.opt.timestep
    dof, body = ids.object_dof, ids.object_body
    saved = m.dof_damping[dof:dof + 6].copy()
    m.dof_damping[dof:dof + 3] = m.body_mass[body] / SETTLE_DAMPING_TAU_S
    m.dof_damping[dof + 3:dof + 6] = m.body_inertia[body] / SETTLE_DAMPING_TAU_S
    try:
        for _ in range(steps):
            mujoco.mj_step(m, d)
        limit = int(round(max_s / m.opt.timestep))
        while steps < limit and not _at_rest(d, dof):
            for _ in range(CHECK_EVERY_STEPS):
                mujoco.mj_step(m, d)
            steps += CHECK_EVERY_STEPS
    finally:
        m.dof_damping[dof:dof + 6] = saved
    for _ in range(int(round(STAND_S / m.opt.timestep))):
        mujoco.mj_step(m, d)
    return steps * m.opt.timestep + STAND_S


def _at_rest(d: mujoco.MjData, dof: int) -> bool:
    v = d.qvel[dof:dof + 6]
    return bool(np.linalg.norm(v[:3]) < REST_LINEAR_M_S and np.linalg.norm(v[3:]) < REST_ANGULAR_RAD_S)


class SettleCache:
    """The last few settled states, keyed by whatever identifies an episode (spec and world)."""

    def __init__(self, size: int = 2) -> None:
        self._states: OrderedDict[Hashable, np.ndarray] = OrderedDict()
        self._size = size

    def restore(self, key: Hashable, m: mujoco.MjModel, d: mujoco.MjData) -> bool:
        state = self._states.get(key)
        if state is None:
            return False
        mujoco.mj_setState(m, d, state, _STATE)
        self._states.move_to_end(key)
        return True

    def store(self, key: Hashable, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        state = np.empty(mujoco.mj_stateSize(m, _STATE))
        mujoco.mj_getState(m, d, state, _STATE)
        self._states[key] = state
        while len(self._states) > self._size:
            self._states.popitem(last=False)
