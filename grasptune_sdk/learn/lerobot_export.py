"""Export a demonstration store as a LeRobot dataset (``lerobot`` extra), loadable by ``LeRobotDataset``.

One LeRobot episode per stored demonstration, in store order, at the 100 Hz control rate. Features:

* ``observation.state`` (27,) the execution vector and ``observation.history`` (36,) the flattened (3, 12)
  history (layouts and names in :mod:`grasptune_sdk.observation`);
* ``observation.images.depth`` / ``.tactile_left`` / ``.tactile_right``: (64, 64, 3) uint8 image streams for
  viewers and vision policies (grey levels: depth 0-:data:`DEPTH_MAX_M` m, indentation 0-:data:`TACTILE_MAX_M` m);
* ``observation.depth_m`` / ``.tactile_left_m`` / ``.tactile_right_m``: the same maps in metres, float32 (64, 64);
* ``action`` (4,) the normalised ``[dx, dy, dz, dyaw]``; ``observation.privileged_cue`` (8,) the teacher's p_t
  (training signal only; never a policy input);
* ``task``: "grasp the <class> with tactile refinement"; the class and the episode's collection meta also go to
  ``meta/grasptune_episodes.jsonl``.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InvalidInputError, MissingDependencyError
from ..observation import CUE_DIM, HISTORY_DIM, HISTORY_LEN, POLICY_GRID, STATE_DIM

FPS = 100  # the simulated control rate: consecutive records are consecutive 10 ms ticks
DEPTH_MAX_M = 0.3
TACTILE_MAX_M = 2.0e-3
STATE_NAMES = ["area_L_k", "area_R_k", "centroid_L_row", "centroid_L_col", "centroid_R_row", "centroid_R_col",
               "peak_L_mm", "peak_R_mm", "balance", "residual_x", "residual_y", "residual_z", "residual_yaw",
               "opening", "close_increment", "freeze", "strong_unilateral", "strict_ready", "soft_ready",
               "left_contact", "right_contact", "progress", "weak_area_k", "forward_scale",
               "depth_target_x", "depth_target_y", "depth_target_seen"]
ACTION_NAMES = ["dx", "dy", "dz", "dyaw"]
CUE_NAMES = ["u_x", "u_y", "u_z", "u_psi", "delta_c", "s_f", "I_freeze", "I_strong"]
MAPS = (("depth", DEPTH_MAX_M), ("tactile_left", TACTILE_MAX_M), ("tactile_right", TACTILE_MAX_M))


def lerobot_features() -> dict[str, dict]:
    """The LeRobot ``features`` dict of an exported store."""
    image = {"dtype": "image", "shape": (*POLICY_GRID, 3), "names": ["height", "width", "channels"]}
    feats: dict[str, dict] = {
        "observation.state": {"dtype": "float32", "shape": (STATE_DIM,), "names": STATE_NAMES},
        "observation.history": {"dtype": "float32", "shape": (HISTORY_LEN * HISTORY_DIM,), "names": None},
        "observation.privileged_cue": {"dtype": "float32", "shape": (CUE_DIM,), "names": CUE_NAMES},
        "action": {"dtype": "float32", "shape": (len(ACTION_NAMES),), "names": ACTION_NAMES},
    }
    for name, _ in MAPS:
        feats[f"observation.images.{name}"] = dict(image)
        feats[f"observation.{name}_m"] = {"dtype": "float32", "shape": POLICY_GRID, "names": ["height", "width"]}
    return feats


def _grey(map_m: np.ndarray, vmax: float) -> np.ndarray:
    u8 = np.clip(np.asarray(map_m, np.float32) / vmax * 255.0, 0, 255).astype(np.uint8)
    return np.repeat(u8[..., None], 3, axis=2)


def task_text(category: str) -> str:
    return f"grasp the {category.replace('_', ' ')} with tactile refinement"


@dataclass(frozen=True)
class LeRobotExport:
    root: Path
    repo_id: str
    episodes: int
    frames: int
    wall_s: float


def require_lerobot():
    """The ``LeRobotDataset`` class, or a :class:`MissingDependencyError` saying what to install."""
    try:
        from lerobot.datasets.lerobot_dataset import LeRobotDataset
    except ImportError as exc:
        raise MissingDependencyError("lerobot", "lerobot", "LeRobot export") from exc
    return LeRobotDataset


def export_lerobot(store_dir: str | os.PathLike[str], out_dir: str | os.PathLike[str],
                   repo_id: str = "grasptune/demonstrations") -> LeRobotExport:
    """Write the store at ``store_dir`` as a LeRobot dataset rooted at ``out_dir`` (which must not exist)."""
    LeRobotDataset = require_lerobot()
    from .dataset import load_dataset

    out = Path(out_dir)
    if out.exists():
        raise InvalidInputError("out", str(out), "a folder that does not exist yet (LeRobot creates it)")
    t0 = time.perf_counter()
    data = load_dataset(store_dir, n_val_per_class=0)
    a = data.arrays
    ds = LeRobotDataset.create(repo_id=repo_id, fps=FPS, features=lerobot_features(), root=out,
                               robot_type="grasptune-sim-parallel-jaw", use_videos=False)
    meta_lines = []
    for index, ep in enumerate(data.episodes):
        for r in range(ep.start, ep.start + ep.n_steps):
            frame = {"observation.state": a.state[r].astype(np.float32),
                     "observation.history": a.history[r].reshape(-1).astype(np.float32),
                     "observation.privileged_cue": a.cue[r].astype(np.float32),
                     "action": a.action[r].astype(np.float32), "task": task_text(ep.category)}
            for name, vmax in MAPS:
                m = getattr(a, name)[r].astype(np.float32)
                frame[f"observation.images.{name}"] = _grey(m, vmax)
                frame[f"observation.{name}_m"] = m
            ds.add_frame(frame)
        ds.save_episode()
        meta_lines.append(json.dumps({"episode_index": index, "grasptune_episode_id": ep.episode_id,
                                      "category": ep.category, "meta": ep.meta}))
    ds.finalize()
    (out / "meta" / "grasptune_episodes.jsonl").write_text("\n".join(meta_lines) + "\n")
    return LeRobotExport(out, repo_id, len(data.episodes), len(a), time.perf_counter() - t0)
