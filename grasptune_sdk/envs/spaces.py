"""The Gymnasium spaces of the refinement environment and the :class:`Observation` -> dict conversion."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from ..observation import ACTION_DIM, CUE_DIM, HISTORY_DIM, HISTORY_LEN, POLICY_GRID, STATE_DIM, Observation

OBS_KEYS = ("depth", "tactile_left", "tactile_right", "state", "history")
DEPTH_MAX_M = 3.0  # the wrist camera's far plane (sim/depth.py FAR_M); 0 = no return
INDENTATION_MAX_M = 0.05  # far beyond any pad indentation (the pads are 20 mm wide): a bound, not a clip


def observation_space() -> spaces.Dict:
    """``depth`` (64, 64) wrist depth (m, 0 = no return), ``tactile_left`` / ``tactile_right`` (64, 64)
    indentation (m), ``state`` the 24-d execution vector, ``history`` the (3, 12) short history
    (layouts in :mod:`grasptune_sdk.observation`). All float32."""
    return spaces.Dict({
        "depth": spaces.Box(0.0, DEPTH_MAX_M, POLICY_GRID, np.float32),
        "tactile_left": spaces.Box(0.0, INDENTATION_MAX_M, POLICY_GRID, np.float32),
        "tactile_right": spaces.Box(0.0, INDENTATION_MAX_M, POLICY_GRID, np.float32),
        "state": spaces.Box(-np.inf, np.inf, (STATE_DIM,), np.float32),
        "history": spaces.Box(-np.inf, np.inf, (HISTORY_LEN, HISTORY_DIM), np.float32),
    })


def action_space() -> spaces.Box:
    """``[dx, dy, dz, dyaw]`` normalised to [-1, 1] in the local TCP frame (the arm's ActionScale)."""
    return spaces.Box(-1.0, 1.0, (ACTION_DIM,), np.float32)


def to_dict(obs: Observation) -> dict[str, np.ndarray]:
    """The policy-visible arrays of ``obs`` as fresh float32 arrays (no sim truth: see observation.py)."""
    raw = (obs.depth_m, obs.tactile_left_m, obs.tactile_right_m, obs.state, obs.history)
    return {k: np.array(v, dtype=np.float32, copy=True) for k, v in zip(OBS_KEYS, raw)}


NO_CUE = np.full(CUE_DIM, np.nan, dtype=np.float32)
