"""Mesh objects for ``--objects DIR``: ``<category>.obj`` / ``.stl`` files (metres, z up) plus ``objects.json``.

Each mesh is re-centred on its bounding box, convex-decomposed with CoACD for collision (MuJoCo collides mesh
geoms as convex hulls, so a single hull of a non-convex object would keep the fingers away from concave
regions), and its parts become the object's geoms. Tactile is computed from exactly those parts (the native
sensor with each part's SDF octree), never from the original surface, so physics and tactile agree
(shared/specs/simulation.md section 6). Decompositions are cached under ``cache_dir`` keyed by the file's
SHA-256 and the CoACD settings; a cached mesh is not parsed again (workers only read the cache).

**Already decomposed**: an ``.obj`` with two or more objects / groups (``o`` / ``g``; a V-HACD or CoACD
collision mesh) that are each convex (closed, and within 1 % of their hull's volume) is used as is, one
geom per object, without CoACD. If any of them is not convex, the whole file is decomposed as one mesh.
``grasptune eval`` decomposes what is missing once, in the parent, before its workers start
(:mod:`.mesh_prep`).

``objects.json`` (optional): ``{"<category>": {"mass_kg": 0.12}}``; without a mass, 500 kg/m^3 times the
decomposed volume is used.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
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
CONVEX_VOLUME_RATIO = 0.99  # an object of a pre-decomposed OBJ counts as convex at >= 99 % of its hull volume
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


CACHE_FORMAT = 2  # 2: parts + their source ("coacd" / "file"); format 1 held CoACD parts only


@dataclass(frozen=True)
class PreparedMesh:
    """The convex parts of one mesh file (re-centred, metres) and where they came from: ``"coacd"`` or
    ``"file"`` (its own convex objects); ``cached`` when they were read from the cache."""

    parts: list[tuple[np.ndarray, np.ndarray]]
    source: str
    cached: bool


def cache_path(path: Path, cache_dir: Path | None) -> Path:
    """Where the parts of ``path`` (this content, these CoACD settings) are cached."""
    key = hashlib.sha256(path.read_bytes()).hexdigest()[:24]
    return (cache_dir or default_cache_dir()) / f"{key}-t{COACD_THRESHOLD}-h{COACD_MAX_HULLS}-v{CACHE_FORMAT}.npz"


def read_cached(cache: Path) -> PreparedMesh | None:
    """The cached parts, or None when there is no (readable) cache file."""
    if not cache.is_file():
        return None
    try:
        with np.load(cache) as z:
            parts = [(z[f"v{i}"], z[f"f{i}"]) for i in range(int(z["n"]))]
            return PreparedMesh(parts, str(z["source"]), cached=True)
    except (OSError, ValueError, KeyError):  # truncated or foreign file: prepare it again
        return None


def _write_cache(cache: Path, prepared: PreparedMesh) -> None:
    cache.parent.mkdir(parents=True, exist_ok=True)
    arrays = {"n": np.array(len(prepared.parts)), "source": np.array(prepared.source)}
    for i, (v, f) in enumerate(prepared.parts):
        arrays[f"v{i}"], arrays[f"f{i}"] = v, f
    tmp = cache.with_suffix(f".{os.getpid()}.tmp.npz")
    np.savez(tmp, **arrays)
    tmp.replace(cache)  # atomic: a parallel reader never sees a half-written file


def prepare_mesh(path: Path, cache_dir: Path | None) -> PreparedMesh:
    """Convex parts of one mesh file: from the cache, else the file's own convex objects, else CoACD now
    (then cached). Raises :class:`InvalidInputError` naming the file for unreadable or badly scaled meshes."""
    cache = cache_path(path, cache_dir)
    cached = read_cached(cache)
    if cached is not None:
        return cached
    v, f = load_mesh_file(path)  # the checks (readable, units, extents) apply to both kinds
    own = convex_parts(path)
    prepared = PreparedMesh(own, "file", False) if own is not None else PreparedMesh(_decompose(v, f), "coacd", False)
    _write_cache(cache, prepared)
    return prepared


def convex_parts(path: Path) -> list[tuple[np.ndarray, np.ndarray]] | None:
    """The objects / groups of a pre-decomposed ``.obj`` (see the module doc), re-centred on their joint
    bounding box, or None when the file is not one (one object, not an OBJ, or a non-convex object)."""
    import trimesh

    if path.suffix.lower() != ".obj":
        return None
    try:
        scene = trimesh.load(str(path), force="scene", split_objects=True, split_groups=True,
                             group_material=False, process=False)
        meshes = [g for g in scene.dump() if isinstance(g, trimesh.Trimesh) and len(g.faces)]
    except Exception:  # unreadable: load_mesh_file reports it with the file name
        return None
    if len(meshes) < 2:
        return None
    parts = []
    for m in meshes:
        m = trimesh.Trimesh(m.vertices, m.faces, process=True)
        if not (m.is_watertight and m.volume >= CONVEX_VOLUME_RATIO * m.convex_hull.volume > 0):
            return None
        parts.append((np.asarray(m.vertices, dtype=np.float64), np.asarray(m.faces, dtype=np.int64)))
    allv = np.concatenate([v for v, _ in parts])
    centre = (allv.max(axis=0) + allv.min(axis=0)) / 2.0
    return [(v - centre, f) for v, f in parts]


def mesh_files(folder: Path) -> list[Path]:
    """The ``<category>.obj|.stl`` files of ``folder``, sorted; clear errors for a missing or empty folder."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InvalidInputError("objects_dir", str(folder), "an existing folder of .obj/.stl meshes")
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in MESH_SUFFIXES)
    if not files:
        raise InvalidInputError("objects_dir", str(folder), "a folder containing at least one .obj or .stl mesh")
    return files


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
    files = mesh_files(folder)
    masses = _read_masses(folder)
    cache = Path(cache_dir) if cache_dir is not None else None
    out: dict[str, ObjectModel] = {}
    for path in files:
        name = path.stem
        if name in out:
            raise InvalidInputError(f"objects/{path.name}", name, "one mesh file per category")
        parts = []
        for pv, pf in prepare_mesh(path, cache).parts:
            hull = trimesh.Trimesh(pv, pf, process=True).convex_hull
            if hull.volume >= MIN_PART_VOLUME_M3:
                parts.append(GeomPart("mesh", vertices_m=np.asarray(hull.vertices), faces=np.asarray(hull.faces)))
        if not parts:
            raise _bad(path, "convex decomposition produced no solid part")
        volume = sum(float(trimesh.Trimesh(p.vertices_m, p.faces).volume) for p in parts)
        mass = masses.get(name, DEFAULT_DENSITY_KG_M3 * volume)
        out[name] = ObjectModel(name, mass, tuple(parts), source=str(path))
    return out
