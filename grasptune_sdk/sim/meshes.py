"""Mesh objects for ``--objects DIR``: ``<category>.obj`` / ``.stl`` files (metres, z up) plus ``objects.json``.

Each mesh is re-centred on its bounding box, convex-decomposed with CoACD for collision (MuJoCo collides mesh
geoms as convex hulls, so a single hull of a non-convex object would keep the fingers away from concave
regions), and its parts become the object's geoms. Tactile is computed from exactly those parts (the native
sensor with each part's SDF octree), never from the original surface, so physics and tactile agree
(shared/specs/simulation.md section 6). Decompositions are cached under ``cache_dir`` keyed by the file's
SHA-256 and the CoACD settings.

``objects.json`` (optional): ``{"<category>": {"mass_kg": 0.12}}``; without a mass, 500 kg/m^3 times the
decomposed volume is used.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np

from ..errors import InvalidInputError, MissingDependencyError
from .catalogue import GeomPart, ObjectModel

MESH_SUFFIXES = (".obj", ".stl")
DEFAULT_DENSITY_KG_M3 = 500.0
COACD_THRESHOLD = 0.05
COACD_MAX_HULLS = 16
MIN_EXTENT_M, MAX_EXTENT_M = 0.005, 0.5
MIN_PART_VOLUME_M3 = 1e-9
ENV_CACHE = "GRASPTUNE_CACHE"


def default_cache_dir() -> Path:
    """``$GRASPTUNE_CACHE/coacd`` or ``~/.cache/grasptune/coacd``."""
    root = os.environ.get(ENV_CACHE)
    return (Path(root) if root else Path.home() / ".cache" / "grasptune") / "coacd"


def _bad(path: Path, got: object, hint: str = "") -> InvalidInputError:
    return InvalidInputError(f"objects/{path.name}", got, "a readable, non-degenerate triangle mesh in metres", hint)


def load_mesh_file(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) float64 and faces (F, 3) int of ``path``, all parts merged, re-centred on the AABB."""
    import trimesh

    try:
        # force="mesh" merges multi-part OBJs; a missing .mtl only drops materials
        mesh = trimesh.load(str(path), force="mesh", process=True)
    except Exception as exc:  # trimesh raises many types for unreadable files
        raise _bad(path, f"unreadable ({type(exc).__name__}: {exc})") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) < 4:
        raise _bad(path, "no triangles")
    v = np.asarray(mesh.vertices, dtype=np.float64)
    if not np.all(np.isfinite(v)):
        raise _bad(path, "non-finite vertices")
    extents = v.max(axis=0) - v.min(axis=0)
    if extents.min() < MIN_EXTENT_M:
        raise _bad(path, f"degenerate: extents {np.round(extents, 4).tolist()} m", "flat or empty geometry")
    if extents.max() > MAX_EXTENT_M:
        raise _bad(path, f"extents {np.round(extents, 3).tolist()}", "larger than 0.5 m: is it in millimetres?")
    v = v - (v.max(axis=0) + v.min(axis=0)) / 2.0
    return v, np.asarray(mesh.faces, dtype=np.int64)


def _decompose(vertices: np.ndarray, faces: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    try:
        import coacd
    except ImportError:
        raise MissingDependencyError("coacd", "meshes", "Convex decomposition of --objects meshes") from None
    coacd.set_log_level("error")
    parts = coacd.run_coacd(coacd.Mesh(vertices, faces), threshold=COACD_THRESHOLD,
                            max_convex_hull=COACD_MAX_HULLS, seed=0)
    return [(np.asarray(v, dtype=np.float64), np.asarray(f, dtype=np.int64)) for v, f in parts]


def decompose_cached(path: Path, vertices: np.ndarray, faces: np.ndarray,
                     cache_dir: Path | None) -> list[tuple[np.ndarray, np.ndarray]]:
    """CoACD parts of the (re-centred) mesh, from the cache when this file was decomposed before."""
    key = hashlib.sha256(path.read_bytes()).hexdigest()[:24] + f"-t{COACD_THRESHOLD}-h{COACD_MAX_HULLS}"
    cache = (cache_dir or default_cache_dir()) / f"{key}.npz"
    if cache.is_file():
        with np.load(cache) as z:
            return [(z[f"v{i}"], z[f"f{i}"]) for i in range(int(z["n"]))]
    parts = _decompose(vertices, faces)
    cache.parent.mkdir(parents=True, exist_ok=True)
    arrays = {"n": np.array(len(parts))}
    for i, (v, f) in enumerate(parts):
        arrays[f"v{i}"], arrays[f"f{i}"] = v, f
    tmp = cache.with_suffix(".tmp.npz")
    np.savez(tmp, **arrays)
    tmp.replace(cache)  # atomic: parallel workers never read a half-written file
    return parts


def _read_masses(folder: Path) -> dict[str, float]:
    f = folder / "objects.json"
    if not f.is_file():
        return {}
    try:
        raw = json.loads(f.read_text())
        masses = {str(k): float(v["mass_kg"]) for k, v in raw.items() if "mass_kg" in v}
    except (ValueError, TypeError, AttributeError, KeyError) as exc:
        raise InvalidInputError("objects/objects.json", str(exc), '{"<category>": {"mass_kg": <float>}}') from None
    for k, m in masses.items():
        if not (0.001 <= m <= 5.0):
            raise InvalidInputError(f"objects/objects.json[{k}].mass_kg", m, "[0.001, 5.0] kg")
    return masses


def load_objects_dir(folder: Path, cache_dir: str | os.PathLike[str] | None = None) -> dict[str, ObjectModel]:
    """Every ``<category>.obj|.stl`` in ``folder`` as an :class:`ObjectModel` of convex mesh parts."""
    import trimesh

    folder = Path(folder)
    if not folder.is_dir():
        raise InvalidInputError("objects_dir", str(folder), "an existing folder of .obj/.stl meshes")
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in MESH_SUFFIXES)
    if not files:
        raise InvalidInputError("objects_dir", str(folder), "a folder containing at least one .obj or .stl mesh")
    masses = _read_masses(folder)
    cache = Path(cache_dir) if cache_dir is not None else None
    out: dict[str, ObjectModel] = {}
    for path in files:
        name = path.stem
        if name in out:
            raise InvalidInputError(f"objects/{path.name}", name, "one mesh file per category")
        v, f = load_mesh_file(path)
        parts = []
        for pv, pf in decompose_cached(path, v, f, cache):
            hull = trimesh.Trimesh(pv, pf, process=True).convex_hull
            if hull.volume >= MIN_PART_VOLUME_M3:
                parts.append(GeomPart("mesh", vertices_m=np.asarray(hull.vertices), faces=np.asarray(hull.faces)))
        if not parts:
            raise _bad(path, "convex decomposition produced no solid part")
        volume = sum(float(trimesh.Trimesh(p.vertices_m, p.faces).volume) for p in parts)
        mass = masses.get(name, DEFAULT_DENSITY_KG_M3 * volume)
        out[name] = ObjectModel(name, mass, tuple(parts), source=str(path))
    return out
