"""The Xense no-load baseline: capture, noise floor, npz file, and ``grasptune xense calibrate``.

Paper (Deployment): ``r_s(u, v) = mean_c |I_s - I0_s|`` of the raw 3-channel Difference image against
a no-load baseline ``I0_s``, and contact area from adaptive baseline thresholds. The baseline is the
mean of ``n_frames`` Difference images taken 0.05 s apart with nothing touching the gel; the noise
floor is the 99.9th percentile of the map (in metres, on the output grid) of the second half of those
frames against the mean of the first half, and the contact threshold is ``threshold_factor`` times
that floor, at least one Difference unit.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Callable

import numpy as np

from grasptune_sdk.errors import InvalidInputError

if TYPE_CHECKING:  # pragma: no cover
    from .xense import XenseTactile

NOISE_QUANTILE = 0.999
THRESHOLD_FACTOR = 2.0


@dataclass(frozen=True)
class XenseBaseline:
    """Per side: mean no-load Difference image (H, W, 3) float32 and the contact threshold in metres."""

    left_image: np.ndarray
    right_image: np.ndarray
    left_threshold_m: float
    right_threshold_m: float
    left_serial: str = ""
    right_serial: str = ""
    n_frames: int = 0
    captured_unix_s: float = 0.0

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        meta = {"left_serial": self.left_serial, "right_serial": self.right_serial, "n_frames": self.n_frames,
                "captured_unix_s": self.captured_unix_s, "left_threshold_m": self.left_threshold_m,
                "right_threshold_m": self.right_threshold_m}
        with open(path, "wb") as f:
            np.savez_compressed(f, left_image=self.left_image, right_image=self.right_image, meta=json.dumps(meta))
        return path

    @classmethod
    def load(cls, path: str | Path) -> "XenseBaseline":
        try:
            with np.load(Path(path), allow_pickle=False) as data:
                meta = json.loads(str(data["meta"]))
                return cls(left_image=data["left_image"].astype(np.float32),
                           right_image=data["right_image"].astype(np.float32), **meta)
        except (OSError, KeyError, ValueError) as exc:
            raise InvalidInputError("baseline", str(path), "an npz written by 'grasptune xense calibrate'",
                                    hint=str(exc)) from None


def capture_baseline(tactile: "XenseTactile", n_frames: int = 20, period_s: float = 0.05,
                     reset_reference: bool = True, sleep: Callable[[float], None] = time.sleep) -> XenseBaseline:
    """Capture a baseline from both sensors; nothing may touch the gels. Also resets the SDK reference."""
    if n_frames < 4:
        raise InvalidInputError("n_frames", n_frames, ">= 4 (half build the baseline, half measure the noise)")
    if reset_reference:
        tactile.reset_reference()
        sleep(2 * period_s)  # let the SDK finish re-taking its own reference
    frames = []
    for _ in range(n_frames):
        frames.append(tactile.read_difference_pair())
        sleep(period_s)
    left = np.stack([f[0] for f in frames]).astype(np.float32)
    right = np.stack([f[1] for f in frames]).astype(np.float32)
    half = n_frames // 2
    thresholds = []
    for side, stack in (("left", left), ("right", right)):
        ref = stack[:half].mean(axis=0)
        maps = np.stack([tactile.map_from_difference(side, img, ref) for img in stack[half:]])
        floor_m = float(np.quantile(maps, NOISE_QUANTILE))
        thresholds.append(max(THRESHOLD_FACTOR * floor_m, tactile.scale_m_per_unit))
    return XenseBaseline(left.mean(axis=0), right.mean(axis=0), thresholds[0], thresholds[1],
                         str(tactile.left_id), str(tactile.right_id), n_frames, time.time())


def add_xense_commands(app) -> None:
    """``grasptune xense calibrate``: capture and save the baseline."""
    import typer

    xense = typer.Typer(help="Xense fingertip sensors.", no_args_is_help=True)

    @xense.command("calibrate")
    def calibrate(left: str = typer.Option(..., help="left sensor serial (e.g. OG000018) or camera index"),
                  right: str = typer.Option(..., help="right sensor serial or camera index"),
                  out: Path = typer.Option(Path("xense_baseline.npz"), help="where to write the baseline"),
                  frames: int = typer.Option(20, help="frames to average (nothing may touch the gels)"),
                  period_s: float = typer.Option(0.05, help="seconds between frames (paper: 0.05)")) -> None:
        """Capture the no-load baseline of both sensors and save it as npz."""
        from grasptune_sdk.errors import GraspTuneError

        from .xense import XenseTactile, parse_sensor_id

        try:
            with XenseTactile(parse_sensor_id(left), parse_sensor_id(right), baseline=None) as tactile:
                baseline = capture_baseline(tactile, frames, period_s)
                baseline.save(out)
        except GraspTuneError as exc:
            typer.echo(f"error: {exc}", err=True)
            raise typer.Exit(1)
        typer.echo(f"saved {out}: {frames} frames; contact thresholds left {baseline.left_threshold_m * 1e6:.1f} um, "
                   f"right {baseline.right_threshold_m * 1e6:.1f} um")

    app.add_typer(xense, name="xense")
