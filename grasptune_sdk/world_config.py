"""Named simulated worlds: what the proposal camera, the physics, the gripper and the sensors are like.

A :class:`WorldConfig` is fixed for a :class:`~grasptune_sdk.sim.SimWorld`'s lifetime; every per-trial draw
from its ranges comes from the trial seed (:mod:`grasptune_sdk.sim.physics_draw`), so every controller of a
trial sees the same world. Plain data, no MuJoCo: the benchmark config validates world names with it. Three presets:

* ``realistic`` (the default): one noisy RGB-D view for the generators, per-trial friction / torsion / mass /
  centre-of-mass / grip-force variation, a Robotiq 2F-85 (85 mm, coupled fingers, 150 mm/s), tactile maps
  with calibration drift, noise, dead taxels and one tick of latency, an oracle with a heavy-tailed error
  centred on what the camera sees, and screening against the observed cloud.
* ``ideal``: the world before these changes, reproduced exactly (same seeds, same outcomes).
* ``hard``: the realistic world with the upper range of pose errors (20-30 mm, 10-15 deg, with depth and
  tilt), the lower third of its friction ranges and a noisier, slower sensor: a distribution for measuring
  where the scripted rules run out, and for oversampling in Stage III (:mod:`grasptune_sdk.learn.stage3`).

Names compose, so each change can be measured alone or removed from the whole: ``ideal+friction`` is the
ideal world with the realistic friction, ``realistic-tactile`` the realistic world with an exact tactile
sensor (:data:`CHANGES` lists the changes and the fields each one sets).

Every value below and its source is listed in docs/simulation.md ("Worlds"); none was chosen for the success
rate it produces.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from typing import Any

from .errors import InvalidInputError
from .types import BUILTIN_GRIPPER, ROBOTIQ_2F85_GRIPPER, GripperSpec


@dataclass(frozen=True)
class GripperModel:
    """Geometry (:class:`GripperSpec`) plus the dynamics a datasheet gives.

    ``max_speed_m_s`` limits how fast the pad-to-pad opening may change (None: the position servo alone);
    ``coupled`` ties both fingers to one motion (a mechanical linkage); ``force_range_n`` is what the gripper
    can be set to.
    """

    spec: GripperSpec
    coupled: bool
    max_speed_m_s: float | None
    force_range_n: tuple[float, float]
    source: str


BUILTIN_HAND = GripperModel(BUILTIN_GRIPPER, coupled=False, max_speed_m_s=None, force_range_n=(0.0, 100.0),
                            source="the original simulated hand: independent force-limited servos, 116 mm")
# Robotiq 2F-85: 85 mm stroke, 20-150 mm/s, 20-235 N, fingers on one linkage (Robotiq 2F-85/2F-140 manual;
# the same figures as the robotiq2f driver's unit mapping, shared/specs/hardware.md 3.2). The hardware path's
# default gripper (`grasptune run --gripper robotiq`). Pads: the 20 x 35 mm tactile sensors the paper mounts.
ROBOTIQ_2F85 = GripperModel(ROBOTIQ_2F85_GRIPPER, coupled=True,
                            max_speed_m_s=0.150, force_range_n=(20.0, 235.0),
                            source="Robotiq 2F-85 datasheet: 85 mm stroke, 20-150 mm/s, 20-235 N, coupled fingers")
GRIPPERS = {"robotiq-2f85": ROBOTIQ_2F85, "builtin-parallel": BUILTIN_HAND}


@dataclass(frozen=True)
class DepthNoise:
    """Dex-Net 2.0's depth-camera model as GIGA/VGN use it ("dex"): ``d * Gamma(k, theta)`` per image plus,
    with probability ``gp_prob``, a spatially correlated Gaussian field (std ``gp_sigma_m``, drawn at
    1/``gp_rescale`` resolution and resized bicubically) on valid pixels; ``dropout`` of pixels read 0."""

    gamma_shape: float = 1000.0
    gamma_scale: float = 0.001
    gp_sigma_m: float = 0.005
    gp_rescale: int = 4
    gp_prob: float = 0.5
    dropout: float = 0.0


@dataclass(frozen=True)
class TactileImperfection:
    """A real fingertip sensor: per-trial gain and offset (calibration drift), per-frame noise, dead taxels
    and the loop's latency. Offsets and noise in metres of indentation-equivalent."""

    gain_range: tuple[float, float] = (0.7, 1.3)
    offset_range_m: tuple[float, float] = (0.0, 5e-5)
    fixed_pattern_sd_m: float = 1e-5
    noise_sd_m: float = 3e-5
    dead_fraction: float = 0.02
    latency_ticks: int = 1


@dataclass(frozen=True)
class OracleError:
    """How far a real generator's grasp lands from a good one, as TCP-frame errors.

    ``centre``: ``"visible"`` centres the grasp on the bounding box of the object points the proposal camera
    sees (noisy depth), ``"com"`` on the true centre of mass. Lateral (TCP x, y) Student-t with ``lateral_df``
    degrees of freedom and scale ``lateral_scale_m``; with probability ``outlier_prob`` the lateral offset is
    instead uniform in ``outlier_range_m`` in a random direction; depth along the approach, yaw, tilt (a
    random axis in the TCP x-y plane) and width are Gaussian, unless a ``*_abs_range`` is set: that error's
    magnitude is then uniform in the range with a random sign (the hard distribution's upper-range errors).
    """

    centre: str = "visible"
    lateral_scale_m: float = 0.006
    lateral_df: float = 3.0
    outlier_prob: float = 0.12
    outlier_range_m: tuple[float, float] = (0.03, 0.05)
    depth_sd_m: float = 0.006
    yaw_sd_rad: float = math.radians(8.0)
    tilt_sd_rad: float = math.radians(5.0)
    width_sd_m: float = 0.005
    depth_abs_range_m: tuple[float, float] | None = None
    yaw_abs_range_rad: tuple[float, float] | None = None
    tilt_abs_range_rad: tuple[float, float] | None = None


CENTRED_ORACLE = OracleError(centre="com", lateral_scale_m=0.0, outlier_prob=0.0, depth_sd_m=0.0, yaw_sd_rad=0.0,
                             tilt_sd_rad=0.0, width_sd_m=0.0)
# The hard distribution's pose errors (issue 11): every grasp 20-30 mm off laterally in a random direction, yaw
# 10-15 deg, depth 6-12 mm and tilt 5-10 deg (one to two of the realistic model's standard deviations).
HARD_ORACLE = OracleError(outlier_prob=1.0, outlier_range_m=(0.020, 0.030),
                          depth_abs_range_m=(0.006, 0.012), yaw_abs_range_rad=(math.radians(10.0), math.radians(15.0)),
                          tilt_abs_range_rad=(math.radians(5.0), math.radians(10.0)))
ORACLE_ERRORS = {"realistic": OracleError(), "centred": CENTRED_ORACLE, "hard": HARD_ORACLE}


@dataclass(frozen=True)
class WorldConfig:
    """One simulated world. ``None`` ranges mean "the ideal world's fixed value" (see :data:`IDEAL`)."""

    name: str
    proposal_views: int = 1
    depth_noise: DepthNoise | None = DepthNoise()
    wrist_depth_noise: DepthNoise | None = DepthNoise(dropout=0.01)
    pad_friction_range: tuple[float, float] = (0.3, 0.9)
    table_friction_range: tuple[float, float] | None = (0.3, 0.8)
    torsion_patch_range_m: tuple[float, float] | None = (0.003, 0.012)
    table_rolling_m: float = 5e-5
    finger_friction_follows: bool = True
    com_offset_sd_m: float = 0.005
    com_offset_max_frac: float = 0.25
    settle_max_s: float = 5.0
    gripper: GripperModel = ROBOTIQ_2F85
    grip_force_range_n: tuple[float, float] | None = (20.0, 30.0)
    tactile: TactileImperfection | None = TactileImperfection()
    oracle_error: OracleError = OracleError()
    screen_observed: bool = True
    shapes: str = "realistic"  # built-in catalogue: "realistic" (tapered mustard, cone strawberry) or "primitive"

    def __post_init__(self) -> None:
        if not 1 <= int(self.proposal_views) <= 64:
            raise InvalidInputError("views", self.proposal_views, "1..64 proposal cameras")
        lo, hi = self.pad_friction_range
        if not 0.05 <= lo <= hi <= 2.0:
            raise InvalidInputError("pad_friction_range", self.pad_friction_range, "0.05 <= lo <= hi <= 2.0")
        if self.grip_force_range_n is not None:
            f_lo, f_hi = self.grip_force_range_n
            g_lo, g_hi = self.gripper.force_range_n
            if not (g_lo <= f_lo <= f_hi <= g_hi):
                raise InvalidInputError("grip_force_range_n", self.grip_force_range_n,
                                        f"inside the {self.gripper.spec.name} range [{g_lo:g}, {g_hi:g}] N")

    @property
    def varies_com(self) -> bool:
        return self.com_offset_sd_m > 0.0

    def with_views(self, views: int | None) -> "WorldConfig":
        """This world with ``views`` fused proposal cameras (None: unchanged)."""
        return self if views is None else replace(self, proposal_views=int(views))

    def to_json(self) -> dict[str, Any]:
        d = asdict(self)
        d["gripper"] = {**asdict(self.gripper), "spec": asdict(self.gripper.spec)}
        return d


REALISTIC = WorldConfig(name="realistic")
IDEAL = WorldConfig(
    name="ideal", proposal_views=6, depth_noise=None, wrist_depth_noise=None, pad_friction_range=(0.8, 1.0),
    table_friction_range=None, torsion_patch_range_m=None, table_rolling_m=5e-4, finger_friction_follows=False,
    com_offset_sd_m=0.0, settle_max_s=0.4, gripper=BUILTIN_HAND, grip_force_range_n=None, tactile=None,
    oracle_error=CENTRED_ORACLE, screen_observed=False, shapes="primitive")
# The upper range of sensor imperfection: gain drift, offsets and noise 1.5-2x the realistic figures, 5 % dead
# taxels, two ticks of latency (a choice, fixed before any measurement: no Xense noise figure is published).
HARD_TACTILE = TactileImperfection(gain_range=(0.6, 1.4), offset_range_m=(0.0, 1e-4), fixed_pattern_sd_m=2e-5,
                                   noise_sd_m=4.5e-5, dead_fraction=0.05, latency_ticks=2)
# The hard evaluation distribution: the realistic world with the upper range of pose errors, the lower third of
# its friction ranges and the upper range of sensor imperfection (docs/simulation.md, "The hard distribution").
HARD = replace(REALISTIC, name="hard", pad_friction_range=(0.3, 0.5), table_friction_range=(0.3, 0.5),
               tactile=HARD_TACTILE, oracle_error=HARD_ORACLE)
WORLDS: dict[str, WorldConfig] = {"realistic": REALISTIC, "ideal": IDEAL, "hard": HARD}
DEFAULT_WORLD = "realistic"
# Each realistic change and the WorldConfig fields it sets (the unit of docs/simulation.md's change-by-change table).
CHANGES: dict[str, tuple[str, ...]] = {
    "views": ("proposal_views", "depth_noise"),  # one noisy camera for the generators
    "friction": ("pad_friction_range", "table_friction_range", "torsion_patch_range_m", "table_rolling_m",
                 "finger_friction_follows"),
    "com": ("com_offset_sd_m", "settle_max_s"),
    "gripper": ("gripper", "grip_force_range_n"),
    "tactile": ("tactile",),
    "wrist": ("wrist_depth_noise",),
    "oracle": ("oracle_error",),
    "screen": ("screen_observed",),
    "shapes": ("shapes",),
}


def world_config(name: str | WorldConfig | None = None) -> WorldConfig:
    """The named world, or ``name`` itself when it already is a config.

    A name is a preset (``realistic`` | ``ideal`` | ``hard``) optionally followed by changes: ``+change`` takes that
    change's fields from the realistic world, ``-change`` from the ideal one (``ideal+friction+com``,
    ``realistic-tactile``).
    """
    if isinstance(name, WorldConfig):
        return name
    text = DEFAULT_WORLD if name is None else str(name).strip()
    parts = text.replace("-", " -").replace("+", " +").split()
    if not parts or parts[0] not in WORLDS:
        raise InvalidInputError("world", name, " | ".join(WORLDS) + ", optionally +change / -change with changes "
                                + ", ".join(CHANGES))
    cfg = WORLDS[parts[0]]
    for token in parts[1:]:
        change = token[1:]
        if change not in CHANGES:
            raise InvalidInputError("world", name, f"changes from: {', '.join(CHANGES)} (e.g. ideal+friction)")
        source = REALISTIC if token[0] == "+" else IDEAL
        cfg = replace(cfg, **{f: getattr(source, f) for f in CHANGES[change]})
    return replace(cfg, name=text) if len(parts) > 1 else cfg
