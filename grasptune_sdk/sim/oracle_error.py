"""The oracle's error model: how far a real generator's top grasp lands from a good one (TCP frame).

A draw is a lateral offset (TCP x, y: Student-t, or with some probability a gross miss of 3-5 cm), a depth
error along the approach, a tilt of the approach about a random axis in the TCP x-y plane, a yaw error and a
width error, all from the episode seed so every controller of a trial gets the same proposal. Parameters:
:class:`~.world_config.OracleError`; how they compare with VGN's and Contact-GraspNet's measured distances from
the oracle: docs/simulation.md ("Oracle error model", `benchmarks/oracle_vs_generators.py`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..geometry import make_pose, matrix_from_rotvec, rot_z, translation
from ..world_config import OracleError

ERROR_STREAM = 0x0E77
MIN_WIDTH_M = 0.005


@dataclass(frozen=True)
class OracleErrorDraw:
    """One draw, TCP frame: metres and radians."""

    lateral_m: tuple[float, float]
    depth_m: float
    tilt_axis_rad: float
    tilt_rad: float
    yaw_rad: float
    width_m: float
    outlier: bool


def draw_oracle_error(error: OracleError, seed: int) -> OracleErrorDraw:
    """The error of the episode ``seed`` (zero everywhere for an error-free model)."""
    rng = np.random.default_rng([int(seed), ERROR_STREAM])
    outlier = bool(rng.random() < error.outlier_prob)
    if outlier:
        r = rng.uniform(*error.outlier_range_m)
        a = rng.uniform(0.0, 2.0 * math.pi)
        lateral = (r * math.cos(a), r * math.sin(a))
    else:
        t = rng.standard_t(error.lateral_df, 2) if error.lateral_scale_m > 0 else np.zeros(2)
        lateral = (float(t[0] * error.lateral_scale_m), float(t[1] * error.lateral_scale_m))
    depth = _error_term(rng, error.depth_sd_m, error.depth_abs_range_m)
    tilt_axis = float(rng.uniform(0.0, 2.0 * math.pi))
    tilt = _error_term(rng, error.tilt_sd_rad, error.tilt_abs_range_rad)
    yaw = _error_term(rng, error.yaw_sd_rad, error.yaw_abs_range_rad)
    return OracleErrorDraw(
        lateral_m=(float(lateral[0]), float(lateral[1])), depth_m=depth, tilt_axis_rad=tilt_axis, tilt_rad=tilt,
        yaw_rad=yaw, width_m=float(rng.normal(0.0, error.width_sd_m)), outlier=outlier)


def _error_term(rng: np.random.Generator, sd: float, abs_range: tuple[float, float] | None) -> float:
    """N(0, sd), or a magnitude uniform in ``abs_range`` with a random sign."""
    if abs_range is None:
        return float(rng.normal(0.0, sd))
    magnitude = float(rng.uniform(*abs_range))
    return magnitude if rng.random() < 0.5 else -magnitude


def is_error_free(error: OracleError) -> bool:
    return (error.lateral_scale_m == 0 and error.outlier_prob == 0 and error.depth_sd_m == 0 and error.tilt_sd_rad == 0
            and error.yaw_sd_rad == 0 and error.width_sd_m == 0 and error.depth_abs_range_m is None
            and error.yaw_abs_range_rad is None and error.tilt_abs_range_rad is None)


def apply_oracle_error(pose: np.ndarray, width_m: float, error: OracleError, seed: int,
                       max_opening_m: float) -> tuple[np.ndarray, float]:
    """``pose`` (T_base_tcp) and ``width_m`` with the seed's error applied in the TCP frame.

    An error-free model returns its inputs untouched (the ideal world's oracle, bit for bit).
    """
    if is_error_free(error):
        return pose, width_m
    e = draw_oracle_error(error, seed)
    axis = np.array([math.cos(e.tilt_axis_rad), math.sin(e.tilt_axis_rad), 0.0])
    R = matrix_from_rotvec(axis * e.tilt_rad) @ rot_z(e.yaw_rad)
    T = np.asarray(pose) @ translation(e.lateral_m[0], e.lateral_m[1], e.depth_m) @ make_pose(R, (0.0, 0.0, 0.0))
    width = float(np.clip(width_m + e.width_m, MIN_WIDTH_M, max_opening_m))
    return T, width
