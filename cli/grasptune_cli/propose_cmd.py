"""``grasptune propose``: convert a generator's output (or run it on a simulated scene) to canonical proposals."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np
import typer

from grasptune_sdk.errors import InvalidInputError

from .output import emit_json, fail, json_stdout, user_errors


def _camera_pose(path: Optional[Path]) -> Optional[np.ndarray]:
    if path is None:
        return None
    try:
        T = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise InvalidInputError("camera-pose", str(path), "a .npy file holding a 4x4 float array") from exc
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise InvalidInputError("camera-pose", f"array of shape {T.shape}", "a finite 4x4 camera-to-base pose")
    return T.astype(np.float64)


def propose(
    generator: str = typer.Argument(..., help="Generator name (see `grasptune plugins`)."),
    input: Optional[Path] = typer.Option(None, "--input", help="The generator's saved output or input file."),
    scene: Optional[str] = typer.Option(None, "--scene", help="Run on a simulated scene of this category."),
    seed: int = typer.Option(0, help="Scene seed (with --scene)."),
    occlusion: float = typer.Option(0.0, help="Nominal occlusion (with --scene)."),
    camera_pose: Optional[Path] = typer.Option(None, "--camera-pose", help=".npy 4x4 camera-to-base pose (OpenCV axes)."),
    weights: Optional[str] = typer.Option(None, help="Weights file or models folder."),
    pad_offset: Optional[float] = typer.Option(None, "--pad-offset", help="Fingertip-end to pad-centre offset (m); 0 = TCP at the fingertips."),
    threshold: Optional[float] = typer.Option(None, help="Keep grasps scoring at least this."),
    top: Optional[int] = typer.Option(None, "--top", help="Keep the K best grasps."),
    allow_pickle: bool = typer.Option(False, "--allow-pickle", help="Allow loading pickled result files (runs code from the file: only for files you trust)."),
    json_out: bool = typer.Option(False, "--json", help="Print the JSON document only."),
) -> None:
    """Print canonical base-frame proposals: {"frame": "base", "proposals": [...], "scene": {...}}."""
    from grasptune_sdk.plugins import build_registry

    with user_errors(), json_stdout(json_out):
        if (input is None) == (scene is None):
            fail("give exactly one of --input FILE or --scene CATEGORY")
        if input is not None and not input.is_file():
            raise InvalidInputError("input", str(input), "an existing file")
        options = dict(weights=weights, pad_offset_m=pad_offset, threshold=threshold, top_k=top,
                       allow_pickle=True if allow_pickle else None)
        adapter = build_registry().make("proposal", generator, {k: v for k, v in options.items() if v is not None})
        scene_doc = None
        if input is not None:
            proposals = adapter.from_file(str(input), camera_pose=_camera_pose(camera_pose))
        else:
            proposals, scene_doc = _from_scene(adapter, scene, seed, occlusion)
        doc = {"frame": "base", "proposals": [p.to_json() for p in proposals]}
        if scene_doc is not None:
            doc["scene"] = scene_doc
    if json_out:
        emit_json(doc)
        return
    for i, p in enumerate(doc["proposals"]):
        t = p["pose"]
        typer.echo(f"{i:3d}  score {p['score']:.3f}  width {p['width_m'] * 1e3:.1f} mm  "
                   f"at ({t[0][3]:.3f}, {t[1][3]:.3f}, {t[2][3]:.3f}) m  [{p['source']}]")
    if scene_doc:
        typer.echo(f"scene: {scene_doc['category']}, admitted {scene_doc['n_admitted']} of {scene_doc['n_proposals']}")


def _from_scene(adapter, category: str, seed: int, occlusion: float):
    from grasptune_sdk.bank import select
    from grasptune_sdk.bench.categories import available_categories
    from grasptune_sdk.execution import ExecutionTiming
    from grasptune_sdk.protocols import SimProposalAdapter
    from grasptune_sdk.sim import EpisodeSpec, SimWorld

    if category not in available_categories(None):
        raise InvalidInputError("scene", category, "a category from: " + ", ".join(available_categories(None)))
    if not isinstance(adapter, SimProposalAdapter):
        raise InvalidInputError("generator", adapter.name, "a generator that runs on simulated scenes")
    with SimWorld() as world:
        info = world.reset(EpisodeSpec(category=category, seed=seed, occlusion=occlusion))
        picked = select(adapter.propose_sim(world, info, np.random.default_rng(seed)), world.screener(ExecutionTiming()))
    scene_doc = {
        "category": info.category, "seed": seed, "occlusion_nominal": occlusion,
        "occlusion_achieved": float(getattr(info, "occlusion_achieved", float("nan"))),
        "object_pose": np.asarray(info.object_pose_base).tolist(),
        "n_proposals": picked.n, "n_admitted": picked.n_admitted,
    }
    return list(picked.admitted), scene_doc
