"""Conformance checkers for plugin authors, in the spirit of Gymnasium's ``check_env``.

Call them from your plugin's own tests (the built-ins' tests and ``examples/thirdparty_plugin`` do)::

    from grasptune_sdk.testing import check_policy
    check_policy(MyPolicy())

Each raises :class:`ConformanceError` with a one-line message naming the component and the first broken
rule, and returns nothing when the component keeps its protocol (:mod:`grasptune_sdk.protocols`): names
lowercase and hyphenated, arrays of the documented shapes, finite, in metres and the base frame.
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np

from ..closure import ClosureSchedule
from ..contact import features
from ..geometry import make_pose, rot_x
from ..observation import ACTION_DIM, CUE_DIM, HISTORY_DIM, HISTORY_LEN, STATE_DIM, Observation, ObservationBuilder
from ..protocols import PolicyOutput
from ..types import ArmState, GraspProposal, TactileFrame

NAME = re.compile(r"^[a-z0-9]+(-[a-z0-9]+)*$")


class ConformanceError(AssertionError):
    """A component breaks its protocol; the message names the component and the rule."""


def _fail(what: Any, rule: str) -> None:
    raise ConformanceError(f"{_name(what)}: {rule}")


def _name(obj: Any) -> str:
    return str(getattr(obj, "name", None) or type(obj).__name__)


def _check_name(obj: Any) -> None:
    name = getattr(type(obj), "name", None)
    if not isinstance(name, str) or not NAME.match(name):
        _fail(obj, f"class attribute 'name' must be lowercase and hyphenated (got {name!r})")


def _check_pose(obj: Any, T: Any, what: str) -> None:
    T = np.asarray(T)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        _fail(obj, f"{what} must be a finite 4x4 pose (got shape {T.shape})")
    R = T[:3, :3]
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or not np.isclose(np.linalg.det(R), 1.0, atol=1e-6):
        _fail(obj, f"{what} rotation is not a proper rotation")
    if not np.allclose(T[3], [0, 0, 0, 1]):
        _fail(obj, f"{what} last row must be [0, 0, 0, 1]")


def sample_observation(left_px: int = 300, right_px: int = 0, shape: tuple[int, int] = (200, 350),
                       seed: int = 0) -> Observation:
    """A policy-visible observation with ``left_px`` / ``right_px`` taxels pressed 0.4 mm (no simulator needed)."""
    rng = np.random.default_rng(seed)
    left, right = np.zeros(shape, np.float32), np.zeros(shape, np.float32)
    left.flat[rng.choice(left.size, left_px, replace=False)] = 4e-4
    right.flat[rng.choice(right.size, right_px, replace=False)] = 4e-4
    f = features(left, right)
    sched = ClosureSchedule()
    return ObservationBuilder(0.116, sched.config).build(
        depth_m=np.full((64, 64), 0.12, np.float32), left_m=left, right_m=right, f=f, decision=sched.update(f, 0),
        residual=np.zeros(4), opening_m=0.06, step=0)


def sample_proposal(width_m: float = 0.06) -> GraspProposal:
    """A top-down proposal 5 cm above the table at (0.4, 0) m, base frame."""
    return GraspProposal(make_pose(rot_x(np.pi), [0.4, 0.0, 0.05]), width_m)


def check_policy(policy: Any, observations: list[Observation] | None = None) -> None:
    """``reset`` then ``act`` on contact patterns (none, left only, right only, both): an action of shape (4,),
    finite, in [-1, 1]; a cue of shape (8,) or None; the same action for the same observation after a reset."""
    _check_name(policy)
    if not isinstance(getattr(policy, "refines", None), bool):
        _fail(policy, "'refines' must be a bool")
    obs_list = observations or [sample_observation(lp, rp) for lp, rp in ((0, 0), (300, 0), (0, 50), (400, 380))]
    for obs in obs_list:
        if obs.state.shape != (STATE_DIM,) or obs.history.shape != (HISTORY_LEN, HISTORY_DIM):
            _fail(policy, "check_policy was given an observation of the wrong layout")
        actions = []
        for _ in range(2):
            policy.reset(sample_proposal())
            out = policy.act(obs)
            if not isinstance(out, PolicyOutput):
                _fail(policy, f"act() must return a PolicyOutput (got {type(out).__name__})")
            a = np.asarray(out.action, dtype=np.float64)
            if a.shape != (ACTION_DIM,) or not np.all(np.isfinite(a)) or np.any(np.abs(a) > 1.0):
                _fail(policy, f"action must be {ACTION_DIM} finite values in [-1, 1] (got {a.tolist()})")
            if out.cue is not None and np.asarray(out.cue).shape != (CUE_DIM,):
                _fail(policy, f"cue must be None or shape ({CUE_DIM},)")
            actions.append(a)
        if not np.allclose(actions[0], actions[1]):
            _fail(policy, "act() after reset() must repeat itself for the same observation")


def check_tactile_backend(tactile: Any, reads: int = 3) -> None:
    """``grid_shape``, ``area_threshold_m`` and ``reads`` frames: both maps of the grid's shape, finite, >= 0
    metres, below 1 cm, with non-decreasing timestamps."""
    _check_name(tactile)
    shape = tuple(getattr(tactile, "grid_shape", ()))
    if len(shape) != 2 or min(shape) < 1:
        _fail(tactile, f"grid_shape must be (rows, cols) (got {shape})")
    thr = getattr(tactile, "area_threshold_m", None)
    if not isinstance(thr, (int, float)) or not 0.0 < float(thr) < 0.01:
        _fail(tactile, f"area_threshold_m must be a contact threshold in metres in (0, 0.01) (got {thr!r})")
    last = -np.inf
    for _ in range(reads):
        frame = tactile.read()
        if not isinstance(frame, TactileFrame):
            _fail(tactile, f"read() must return a TactileFrame (got {type(frame).__name__})")
        for side, m in (("left", frame.left_m), ("right", frame.right_m)):
            m = np.asarray(m)
            if m.shape != shape:
                _fail(tactile, f"{side} map has shape {m.shape}, grid_shape says {shape}")
            if not np.all(np.isfinite(m)) or m.min() < 0.0 or m.max() >= 0.01:
                _fail(tactile, f"{side} map must be finite indentation in [0, 0.01) metres")
        if frame.timestamp_s < last:
            _fail(tactile, "frame timestamps must not go backwards")
        last = frame.timestamp_s
    if not callable(getattr(tactile, "close", None)):
        _fail(tactile, "close() is missing")


def check_arm_backend(arm: Any, ticks: int = 3) -> None:
    """Constants (period, gripper, speed limit) and ``ticks`` periods: ``state()`` a finite base-frame TCP pose and
    finger width within the gripper's opening, time advancing with each ``sync()``; the motion methods exist."""
    _check_name(arm)
    period = getattr(arm, "control_period_s", None)
    if not isinstance(period, (int, float)) or not 0.0 < period <= 0.1:
        _fail(arm, f"control_period_s must be in (0, 0.1] seconds (got {period!r})")
    spec = getattr(arm, "gripper_spec", None)
    if spec is None or not 0.0 < getattr(spec, "max_opening_m", 0.0) <= 0.3:
        _fail(arm, "gripper_spec.max_opening_m must be in (0, 0.3] metres")
    if not hasattr(arm, "scripted_speed_m_s"):
        _fail(arm, "scripted_speed_m_s is missing (None for an arm without a speed limit)")
    speed = arm.scripted_speed_m_s
    if speed is not None and not 0.0 < float(speed) <= 2.0:
        _fail(arm, f"scripted_speed_m_s must be None or in (0, 2] m/s (got {speed!r})")
    if getattr(arm, "action_scale", None) is None:
        _fail(arm, "action_scale is missing")
    for method in ("servo_tcp", "command_fingers", "sync", "stop", "close"):
        if not callable(getattr(arm, method, None)):
            _fail(arm, f"{method}() is missing")
    t_last = -np.inf
    for _ in range(ticks):
        s = arm.state()
        if not isinstance(s, ArmState):
            _fail(arm, f"state() must return an ArmState (got {type(s).__name__})")
        _check_pose(arm, s.tcp_pose_base, "state().tcp_pose_base")
        if not (np.isfinite(s.finger_width_m) and -1e-3 <= s.finger_width_m <= spec.max_opening_m + 1e-3):
            _fail(arm, f"finger_width_m {s.finger_width_m} outside [0, {spec.max_opening_m}] metres")
        if s.time_s <= t_last:
            _fail(arm, "state().time_s must advance with each sync()")
        t_last = s.time_s
        arm.sync()


def check_proposal_adapter(adapter: Any, world: Any = None, seed: int = 0) -> None:
    """``name`` and ``from_file``; with a reset :class:`~grasptune_sdk.sim.SimWorld` and a ``propose_sim``:
    a list of :class:`GraspProposal` in the base frame (proper 4x4 poses, widths within the world's gripper,
    finite scores), the same list again for the same ``rng`` seed."""
    _check_name(adapter)
    if not callable(getattr(adapter, "from_file", None)):
        _fail(adapter, "from_file(path, camera_pose=None) is missing")
    if world is None:
        return
    if not callable(getattr(adapter, "propose_sim", None)):
        _fail(adapter, "propose_sim(world, scene, rng) is missing (needed to run in simulation)")
    runs = [adapter.propose_sim(world, world.scene, np.random.default_rng(seed)) for _ in range(2)]
    for out in runs:
        if not isinstance(out, list) or not all(isinstance(p, GraspProposal) for p in out):
            _fail(adapter, "propose_sim must return a list of GraspProposal")
    max_open = world.gripper.spec.max_opening_m
    for p in runs[0]:
        _check_pose(adapter, p.pose, "proposal pose")
        if not (0.0 < p.width_m <= max_open + 1e-9) or not np.isfinite(p.score):
            _fail(adapter, f"proposal width {p.width_m} m must be in (0, {max_open}] and its score finite")
    if len(runs[0]) != len(runs[1]) or any(not np.allclose(a.pose, b.pose) for a, b in zip(*runs)):
        _fail(adapter, "propose_sim must give the same proposals for the same scene and rng seed")
