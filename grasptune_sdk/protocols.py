"""The contracts a plugin implements. Every component class carries a lowercase hyphenated ``name``.

Kinds: ``arm``, ``tactile``, ``camera``, ``gripper``, ``proposal``, ``policy``. A class may declare
``requires = ("module", ...)``: the optional vendor modules it imports lazily, which
``grasptune plugins`` checks without building the component.

Lifecycle of hardware-facing components: construct (connects), use, ``close()``. ``close`` stops motion
first and is safe to call twice; every such component is a context manager.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, ClassVar, Protocol, runtime_checkable

import numpy as np

from .types import ActionScale, ArmState, GraspProposal, GripperSpec, TactileFrame

if TYPE_CHECKING:  # pragma: no cover
    from .observation import Observation


@runtime_checkable
class ArmBackend(Protocol):
    """Owns the TCP, the fingers and the clock of one manipulator (sim or real).

    Only :mod:`grasptune_sdk.envelope` calls :meth:`servo_tcp`; everything else reads state.
    ``sync`` advances (sim) or waits (hardware) one control period.

    Attributes the Refiner reads: ``control_period_s`` (seconds per ``sync``), ``gripper_spec`` (opening
    limits, metres), ``action_scale`` (the envelope's per-tick step sizes) and ``scripted_speed_m_s``: the
    TCP speed limit (m/s) that stretches the scripted approach and lift, or None for an arm that follows
    them at their nominal durations (simulation).
    """

    name: ClassVar[str]
    action_scale: ActionScale
    control_period_s: float
    gripper_spec: GripperSpec
    scripted_speed_m_s: float | None

    def state(self) -> ArmState: ...

    def servo_tcp(self, pose_base: np.ndarray) -> None:
        """Command the TCP toward ``pose_base`` (4x4, base frame). Non-blocking."""

    def command_fingers(self, width_m: float, force_n: float) -> None:
        """Command the finger opening (metres) with a grip-force limit (newtons)."""

    def sync(self) -> None: ...

    def stop(self) -> None:
        """Stop all motion now (idempotent)."""

    def close(self) -> None: ...


@runtime_checkable
class TactileBackend(Protocol):
    """Reads both fingers' indentation maps (metres) on a fixed grid, convention in :mod:`.types`.

    ``area_threshold_m`` is the indentation (metres) above which a taxel counts as in contact: the
    Refiner's contact features use it (simulation: the paper's 0.1 mm; a real sensor: above its noise).
    """

    name: ClassVar[str]
    grid_shape: tuple[int, int]
    area_threshold_m: float

    def read(self) -> TactileFrame: ...

    def close(self) -> None: ...


@runtime_checkable
class DepthCamera(Protocol):
    """The policy's local depth view D_t: (64, 64) float32 metres, 0 where there is no return."""

    name: ClassVar[str]

    def local_depth(self) -> np.ndarray: ...

    def close(self) -> None: ...


@runtime_checkable
class Policy(Protocol):
    """Maps a policy-visible :class:`~grasptune_sdk.observation.Observation` to a normalised action.

    ``refines = False`` (the raw controller) makes the Refiner close from the nominal proposal
    without any refinement tick. ``act`` returns ``a in [-1, 1]^4 = [dx, dy, dz, dyaw]`` in the
    local TCP frame, optionally with the 8-d privileged cue p_t (scripted controller only).
    """

    name: ClassVar[str]
    refines: bool

    def reset(self, proposal: GraspProposal) -> None: ...

    def act(self, obs: "Observation") -> "PolicyOutput": ...


class PolicyOutput:
    """``action``: (4,) normalised; ``cue``: (8,) p_t or None. Plain class so policies stay cheap."""

    __slots__ = ("action", "cue")

    def __init__(self, action: np.ndarray, cue: np.ndarray | None = None) -> None:
        self.action = action
        self.cue = cue


@runtime_checkable
class ProposalAdapter(Protocol):
    """Converts a generator's native output to canonical :class:`GraspProposal` s (base frame).

    ``from_file`` converts a saved output (``camera_pose``: the 4x4 ``T_base_camera``; None when the file
    is already in the base frame). Proposals come best first, widths in metres. A generator that can run in
    simulation also implements :class:`SimProposalAdapter`.
    """

    name: ClassVar[str]

    def from_file(self, path: str, camera_pose: np.ndarray | None = None) -> list[GraspProposal]: ...


@runtime_checkable
class SimProposalAdapter(ProposalAdapter, Protocol):
    """A proposal adapter that also runs on a simulated scene (``grasptune eval`` / ``collect`` / ``propose --scene``).

    ``propose_sim(world, scene, rng)``: ``world`` a :class:`~grasptune_sdk.sim.SimWorld` reset to ``scene``
    (its :class:`~grasptune_sdk.sim.SceneInfo`); ``rng`` the trial's generator for any sampling. Returns
    base-frame proposals best first for ``world.gripper``; an empty list when it finds none.
    """

    def propose_sim(self, world, scene, rng: np.random.Generator) -> list[GraspProposal]: ...
