"""Triangle meshes and surface samples of object parts (body frame, metres).

Used wherever the simulator needs an object's collision geometry outside MuJoCo: the resting height at spawn
and the oracle's width search. Primitives are tessellated finely enough that widths are within ~0.2 mm.
"""

from __future__ import annotations

import mujoco
import numpy as np
import trimesh

from .catalogue import GeomPart, ObjectModel


def _quat_to_matrix(q_wxyz: tuple[float, float, float, float]) -> np.ndarray:
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, np.asarray(q_wxyz, dtype=np.float64) / np.linalg.norm(q_wxyz))
    return R.reshape(3, 3)


def part_mesh(part: GeomPart) -> trimesh.Trimesh:
    """The part as a closed triangle mesh in the object body frame."""
    s = part.size_m
    if part.kind == "mesh":
        return trimesh.Trimesh(np.asarray(part.vertices_m), np.asarray(part.faces), process=False)
    if part.kind == "sphere":
        mesh = trimesh.creation.icosphere(subdivisions=4, radius=s[0])
    elif part.kind == "ellipsoid":
        mesh = trimesh.creation.icosphere(subdivisions=4, radius=1.0)
        mesh.apply_scale(np.asarray(s[:3]))
    elif part.kind == "box":
        mesh = trimesh.creation.box(extents=2.0 * np.asarray(s[:3]))
    elif part.kind == "cylinder":
        mesh = trimesh.creation.cylinder(radius=s[0], height=2.0 * s[1], sections=96)
    elif part.kind == "capsule":
        mesh = trimesh.creation.capsule(radius=s[0], height=2.0 * s[1], count=[48, 48])
    else:
        raise ValueError(f"unknown part kind {part.kind!r}")
    T = np.eye(4)
    T[:3, :3] = _quat_to_matrix(part.quat_wxyz)
    T[:3, 3] = part.pos_m
    mesh.apply_transform(T)
    return mesh


def object_mesh(model: ObjectModel) -> trimesh.Trimesh:
    """All parts concatenated (overlaps kept): the object's collision geometry as one triangle soup."""
    return trimesh.util.concatenate([part_mesh(p) for p in model.parts])


def lowest_point_m(model: ObjectModel) -> float:
    """Lowest z (metres) of the collision geometry in the body frame, i.e. how far below the origin it rests."""
    return float(object_mesh(model).vertices[:, 2].min())


def surface_points(model: ObjectModel, spacing_m: float = 0.0015, max_points: int = 60000,
                   seed: int = 0) -> np.ndarray:
    """(N, 3) points on the collision geometry, body frame: all vertices plus area-uniform samples.

    Vertices keep box edges and corners exact; the samples fill large flat faces. ``seed`` makes the sample
    deterministic, so the oracle gives the same grasp for the same scene.
    """
    rng = np.random.default_rng(seed)
    clouds = []
    for part in model.parts:
        mesh = part_mesh(part)
        n = int(min(max_points, max(200, mesh.area / spacing_m**2)))
        # barycentric sampling with our own generator (trimesh's sampler uses global state)
        tri = mesh.triangles
        area = mesh.area_faces
        idx = rng.choice(len(tri), size=n, p=area / area.sum())
        u, v = rng.random(n), rng.random(n)
        flip = u + v > 1
        u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
        t = tri[idx]
        clouds.append(t[:, 0] + u[:, None] * (t[:, 1] - t[:, 0]) + v[:, None] * (t[:, 2] - t[:, 0]))
        clouds.append(np.asarray(mesh.vertices))
    return np.concatenate(clouds, axis=0)
