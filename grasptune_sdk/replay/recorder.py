"""``EpisodeRecorder``: the Refiner's observer that captures what a replay shows, tick by tick.

It implements the observer hooks (``grasptune_episode_start``, ``grasptune_tick``, ``grasptune_step``,
``grasptune_episode_end``) as a plugin object registered for the episode, so the recorded episode is the benchmark's own loop, not a copy of it. On each
captured tick it reads the simulator without advancing it or touching any sensor's noise stream: the exact
tactile maps and wrist depth (``peek``: what a real sensor's imperfections would hide, which is what a replay is
for), an offscreen scene render, the TCP and object poses. Physics is identical with and without the recorder (tests/replay checks the outcome, the step
count and the final residual).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..contact import features
from ..hookspecs import hookimpl
from ..observers import RunInfo, TickInfo
from ..sim.judge import object_pose
from ..types import Outcome, Phase, StepRecord
from .scene_view import SceneView


@dataclass(frozen=True)
class TickFrame:
    """One captured control tick. Base frame, SI units; maps in the convention of :mod:`grasptune_sdk.types`.

    ``residual`` is the envelope's ``(dx_m, dy_m, dz_m, dyaw_rad)`` relative to the proposal; ``trigger`` why final
    closure fired ("" until it has); ``scene_rgb`` the offscreen render (None when not rendered).
    """

    tick: int
    time_s: float
    phase: str
    trigger: str
    residual: np.ndarray
    tactile_left_m: np.ndarray
    tactile_right_m: np.ndarray
    depth_m: np.ndarray
    tcp_pose_base: np.ndarray
    object_pose_base: np.ndarray
    finger_width_m: float
    area_left_px: float
    area_right_px: float
    peak_left_m: float
    peak_right_m: float
    balance: float
    scene_rgb: np.ndarray | None = None


@dataclass
class Recording:
    """Everything one episode left: captured frames, the refinement records, and the outcome."""

    frames: list[TickFrame] = field(default_factory=list)
    steps: list[StepRecord] = field(default_factory=list)
    outcome: Outcome | None = None
    proposal_pose_base: np.ndarray | None = None


class EpisodeRecorder:
    """Attach with ``Observers.attached(recorder)`` (or ``TrialWorker.run_trial(..., observer=recorder)``).

    Captures every ``every``-th control tick (every tick while refining: those are the ticks the policy acts on)
    and the end of the episode. ``render`` adds the offscreen scene view to each frame.
    """

    def __init__(self, world, every: int = 2, render: bool = True, view: SceneView | None = None) -> None:
        if every < 1:
            raise ValueError("every must be >= 1")
        self.world, self.every = world, int(every)
        self.view = (view or SceneView(world)) if render else None
        self.recording = Recording()
        self._last: TickInfo | None = None
        self._tick = 0

    # -- observer hooks -----------------------------------------------------------------------------------
    @hookimpl
    def grasptune_episode_start(self, proposal, run: RunInfo) -> None:
        self.recording = Recording(proposal_pose_base=np.array(proposal.pose))
        self._last, self._tick = None, 0

    @hookimpl
    def grasptune_tick(self, tick: TickInfo) -> None:
        self._tick = tick.tick
        self._last = tick
        if tick.phase == Phase.REFINE or self._tick % self.every == 0:
            self.recording.frames.append(self.capture(tick))

    @hookimpl
    def grasptune_step(self, record: StepRecord) -> None:
        self.recording.steps.append(record)

    @hookimpl
    def grasptune_episode_end(self, outcome: Outcome) -> None:
        self.recording.outcome = outcome
        if self._last is not None:
            self.recording.frames.append(self.capture(self._last, phase=outcome.phase.value))

    # -- capture --------------------------------------------------------------------------------------------
    def capture(self, tick: TickInfo, phase: str | None = None) -> TickFrame:
        """Read the simulator at this instant (never steps it)."""
        w = self.world
        tactile = w.tactile.peek()
        f = features(tactile.left_m, tactile.right_m)  # exact maps: the paper's 0.1 mm criterion
        depth = np.nan_to_num(w.camera.peek(), nan=0.0)
        obj = object_pose(w.data, w.ids.object_qpos)  # sim truth from qpos: for the replay only, never a policy
        state = w.arm.state()
        residual = np.asarray(tick.residual, dtype=np.float64).copy()
        return TickFrame(
            tick=self._tick, time_s=float(state.time_s), phase=phase or tick.phase.value,
            trigger=tick.closure_trigger if tick.refines else "raw (no refinement)",
            residual=residual, tactile_left_m=tactile.left_m.copy(), tactile_right_m=tactile.right_m.copy(),
            depth_m=depth.astype(np.float32), tcp_pose_base=state.tcp_pose_base.copy(), object_pose_base=obj.copy(),
            finger_width_m=float(state.finger_width_m), area_left_px=f.left.area_px, area_right_px=f.right.area_px,
            peak_left_m=f.left.peak_m, peak_right_m=f.right.peak_m, balance=f.balance,
            scene_rgb=self.view.render() if self.view is not None else None,
        )
