"""The replay's Rerun recording (``.rrd``, ``replay`` extra): the same streams as the MP4 on shared timelines.

Timelines ``tick`` (control ticks) and ``sim_time`` (seconds). Entities: ``scene/rgb``; ``tactile/left`` and
``tactile/right`` (depth images, metres of indentation); ``wrist/depth`` (metres); ``world/tcp`` and
``world/object`` (base-frame transforms), ``world/proposal`` (static); ``contact/*`` and ``residual/*`` scalars;
``phase`` text events whenever the phase or the closure trigger changes. Open with ``rerun FILE.rrd``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import MissingDependencyError
from .recorder import Recording, TickFrame


def _rr():
    try:
        import rerun as rr
    except ImportError as exc:
        raise MissingDependencyError("rerun-sdk", "replay", "Replay recordings (.rrd)") from exc
    return rr


def _transform(rr, T: np.ndarray, axis_length: float = 0.05):
    return rr.Transform3D(translation=T[:3, 3], mat3x3=T[:3, :3], axis_length=axis_length)


def _log_frame(rec, rr, f: TickFrame) -> None:
    rec.set_time("tick", sequence=f.tick)
    rec.set_time("sim_time", duration=f.time_s)
    if f.scene_rgb is not None:
        rec.log("scene/rgb", rr.Image(f.scene_rgb))
    rec.log("tactile/left", rr.DepthImage(f.tactile_left_m, meter=1.0))
    rec.log("tactile/right", rr.DepthImage(f.tactile_right_m, meter=1.0))
    rec.log("wrist/depth", rr.DepthImage(f.depth_m, meter=1.0))
    rec.log("world/tcp", _transform(rr, f.tcp_pose_base))
    rec.log("world/object", _transform(rr, f.object_pose_base, 0.03))
    scalars = {"contact/area_left_px": f.area_left_px, "contact/area_right_px": f.area_right_px,
               "contact/peak_left_mm": f.peak_left_m * 1e3, "contact/peak_right_mm": f.peak_right_m * 1e3,
               "contact/balance": f.balance, "gripper/opening_mm": f.finger_width_m * 1e3,
               "residual/dx_mm": f.residual[0] * 1e3, "residual/dy_mm": f.residual[1] * 1e3,
               "residual/dz_mm": f.residual[2] * 1e3, "residual/dyaw_deg": float(np.degrees(f.residual[3]))}
    for path, value in scalars.items():
        rec.log(path, rr.Scalars(float(value)))


def write_rrd(recording: Recording, path: str | Path, title: str = "") -> Path:
    """Write ``recording`` as a Rerun file at ``path``; returns the path."""
    rr = _rr()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rec = rr.RecordingStream("grasptune_replay")
    rec.save(path)
    rec.log("description", rr.TextDocument(title or "GraspTune replay"), static=True)
    if recording.proposal_pose_base is not None:
        rec.log("world/proposal", _transform(rr, recording.proposal_pose_base, 0.04), static=True)
    last = None
    for f in recording.frames:
        _log_frame(rec, rr, f)
        if (f.phase, f.trigger) != last:
            rec.log("phase", rr.TextLog(f"phase {f.phase}" + (f", closure trigger {f.trigger}" if f.trigger else "")))
            last = (f.phase, f.trigger)
    if recording.outcome is not None:
        o = recording.outcome
        rec.log("phase", rr.TextLog(f"outcome: {'held' if o.stable_hold else 'failed'} ({o.reason})"))
    rec.flush()
    rec.disconnect()
    return path
