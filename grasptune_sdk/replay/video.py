"""The replay MP4: scene render, both tactile maps, the wrist depth image and the residual over time per frame.

Frames are composed with OpenCV (already a core dependency) and encoded by imageio-ffmpeg (``replay`` extra).
Layout (960 x 560 px): scene top left; tactile L / R and depth top right with the phase, closure trigger, time
and contact areas written beside them; the residual (dx, dy, dz in mm, dyaw in deg) over the whole episode along
the bottom with a cursor at the frame's time.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from ..errors import MissingDependencyError
from .recorder import TickFrame

WIDTH, HEIGHT = 960, 560
TACTILE_MAX_M = 1.5e-3  # colour scale of the tactile maps (indentation), fixed so frames compare
DEPTH_MAX_M = 0.25  # colour scale of the wrist depth (no return = black)
PLOT_TOP = 372
RESIDUAL_SERIES = (("dx mm", 1e3, (66, 133, 244)), ("dy mm", 1e3, (219, 68, 55)), ("dz mm", 1e3, (15, 157, 88)),
                   ("dyaw deg", 180.0 / np.pi, (244, 160, 0)))  # label, scale to display units, RGB


def _text(img: np.ndarray, s: str, xy: tuple[int, int], scale: float = 0.5, color=(235, 235, 235), bold=1) -> None:
    cv2.putText(img, s, xy, cv2.FONT_HERSHEY_SIMPLEX, scale, color, bold, cv2.LINE_AA)


def _colour(map_: np.ndarray, vmax: float, size: tuple[int, int], cmap: int) -> np.ndarray:
    u8 = np.clip(np.asarray(map_, np.float32) / vmax * 255.0, 0, 255).astype(np.uint8)
    rgb = cv2.cvtColor(cv2.applyColorMap(u8, cmap), cv2.COLOR_BGR2RGB)
    return cv2.resize(rgb, size, interpolation=cv2.INTER_AREA if u8.shape[1] > size[0] else cv2.INTER_NEAREST)


def _paste(canvas: np.ndarray, img: np.ndarray, x: int, y: int) -> None:
    h, w = img.shape[:2]
    canvas[y:y + h, x:x + w] = img


class ResidualPlot:
    """The bottom strip: every residual component over the episode's time axis (drawn once, cursor per frame)."""

    def __init__(self, frames: list[TickFrame], width: int = WIDTH, height: int = HEIGHT - PLOT_TOP) -> None:
        self.w, self.h = width, height
        self.t = np.array([f.time_s for f in frames])
        self.t0, self.t1 = float(self.t.min()), float(max(self.t.max(), self.t.min() + 1e-6))
        vals = np.array([[f.residual[i] * k for i, (_, k, _) in enumerate(RESIDUAL_SERIES)] for f in frames])
        lim = max(1.0, float(np.abs(vals).max()) * 1.1)
        self.vals, self.lim = vals, lim
        self.base = np.full((height, width, 3), 28, np.uint8)
        self._draw_axes()

    def _xy(self, t: np.ndarray, v: np.ndarray) -> np.ndarray:
        x = 60 + (t - self.t0) / (self.t1 - self.t0) * (self.w - 80)
        y = 22 + (1 - (v + self.lim) / (2 * self.lim)) * (self.h - 44)
        return np.stack([x, y], axis=1).astype(np.int32)

    def _draw_axes(self) -> None:
        b = self.base
        zero = self._xy(np.array([self.t0, self.t1]), np.zeros(2))
        cv2.line(b, tuple(zero[0]), tuple(zero[1]), (90, 90, 90), 1)
        _text(b, f"+{self.lim:.1f}", (4, 26), 0.4)
        _text(b, f"-{self.lim:.1f}", (4, self.h - 18), 0.4)
        _text(b, "residual vs proposal", (60, 15), 0.45)
        for i, (label, _, rgb) in enumerate(RESIDUAL_SERIES):
            pts = self._xy(self.t, self.vals[:, i])
            cv2.polylines(b, [pts.reshape(-1, 1, 2)], False, rgb, 2, cv2.LINE_AA)
            _text(b, label, (260 + 110 * i, 15), 0.45, rgb)
        _text(b, f"t = {self.t0:.2f} s", (60, self.h - 4), 0.4)
        _text(b, f"{self.t1:.2f} s", (self.w - 80, self.h - 4), 0.4)

    def at(self, time_s: float) -> np.ndarray:
        img = self.base.copy()
        x = int(self._xy(np.array([time_s]), np.zeros(1))[0, 0])
        cv2.line(img, (x, 18), (x, self.h - 20), (255, 255, 255), 1)
        return img


def compose(frame: TickFrame, plot: ResidualPlot, title: str) -> np.ndarray:
    """One video frame (HEIGHT, WIDTH, 3) uint8 RGB."""
    canvas = np.full((HEIGHT, WIDTH, 3), 18, np.uint8)
    if frame.scene_rgb is not None:
        _paste(canvas, cv2.resize(frame.scene_rgb, (480, 360)), 0, 0)
    _text(canvas, title, (8, 20), 0.5)
    x0 = 492
    size = (220, 126)  # pad length (columns, palm -> fingertip) across, pad width (rows, TCP x) down
    for k, (name, m) in enumerate((("tactile L", frame.tactile_left_m), ("tactile R", frame.tactile_right_m))):
        x = x0 + k * 236
        _text(canvas, f"{name}  {frame.area_left_px if k == 0 else frame.area_right_px:.0f} px", (x, 18), 0.45)
        _paste(canvas, _colour(m, TACTILE_MAX_M, size, cv2.COLORMAP_INFERNO), x, 26)
    _text(canvas, f"scale 0-{TACTILE_MAX_M * 1e3:.1f} mm indentation", (x0, 168), 0.4, (170, 170, 170))
    _text(canvas, "wrist depth", (x0, 192), 0.45)
    _paste(canvas, _colour(frame.depth_m, DEPTH_MAX_M, (160, 160), cv2.COLORMAP_VIRIDIS), x0, 200)
    lines = [f"phase: {frame.phase}", f"closure trigger: {frame.trigger or '-'}", f"t = {frame.time_s:.2f} s"
             f"  (tick {frame.tick})", f"opening {frame.finger_width_m * 1e3:.1f} mm", f"balance {frame.balance:+.2f}",
             f"peak L/R {frame.peak_left_m * 1e3:.2f} / {frame.peak_right_m * 1e3:.2f} mm"]
    for i, s in enumerate(lines):
        _text(canvas, s, (670, 215 + 24 * i), 0.55 if i < 2 else 0.48, (255, 210, 80) if i < 2 else (235, 235, 235),
              2 if i < 2 else 1)
    _paste(canvas, plot.at(frame.time_s), 0, PLOT_TOP)
    return canvas


def write_mp4(frames: list[TickFrame], path: str | Path, title: str = "", fps: int = 25) -> Path:
    """Encode ``frames`` as an H.264 MP4 at ``path``; returns the path."""
    if not frames:
        raise ValueError("no frames to write")
    try:
        import imageio.v2 as imageio
    except ImportError as exc:
        raise MissingDependencyError("imageio-ffmpeg", "replay", "Replay videos") from exc
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    plot = ResidualPlot(frames)
    with imageio.get_writer(path, fps=fps, codec="libx264", quality=7, macro_block_size=8) as writer:
        for f in frames:
            writer.append_data(compose(f, plot, title))
    return path
