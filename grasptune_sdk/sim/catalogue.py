"""The 20 benchmark object classes as MuJoCo primitives or small compositions of primitives.

Each :class:`ObjectModel` is described in its own body frame in its **resting orientation** (z up, lowest
point of the geometry at ``z = 0`` after :func:`lowest_point_m` is subtracted at spawn). Masses are the YCB
(Yale GRABLab) values, sizes the YCB google_16k bounding boxes, both as collected in
``shared/specs/simulation.md`` section 6; every model there lifted and held for 3 s with the contact settings
used by :mod:`grasptune_sdk.sim.scene`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

CATEGORIES: tuple[str, ...] = (
    "apple", "banana", "baseball", "cracker_box", "foam_brick", "golf_ball", "lemon", "mustard_bottle",
    "orange", "pear", "peach", "screwdriver", "plum", "potted_meat_can", "racquetball", "rubiks_cube",
    "softball", "strawberry", "tennis_ball", "tomato_soup_can",
)

PRIMITIVE_KINDS = ("sphere", "ellipsoid", "box", "cylinder", "capsule", "mesh")


@dataclass(frozen=True)
class GeomPart:
    """One collision geom of an object, in the object body frame (metres, quaternion w-x-y-z).

    ``size_m`` follows MuJoCo's convention per kind: sphere ``(r,)``, ellipsoid/box ``(hx, hy, hz)``
    half-extents, cylinder/capsule ``(r, half_length)`` along local z. Mesh parts carry ``vertices_m`` (V, 3)
    and ``faces`` (F, 3) instead, already in the body frame.
    """

    kind: str
    size_m: tuple[float, ...] = ()
    pos_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quat_wxyz: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    vertices_m: np.ndarray | None = field(default=None, compare=False, repr=False)
    faces: np.ndarray | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class ObjectModel:
    """A graspable object: its parts, nominal mass and where it came from."""

    category: str
    mass_kg: float
    parts: tuple[GeomPart, ...]
    source: str = "primitive"  # "primitive" (built-in catalogue) or the mesh file it was loaded from

    @property
    def has_mesh(self) -> bool:
        return any(p.kind == "mesh" for p in self.parts)


def _quat_x90() -> tuple[float, float, float, float]:
    """Rotation putting a local-z axis (cylinder/capsule) along body x."""
    s = math.sqrt(0.5)
    return (s, 0.0, s, 0.0)  # 90 deg about y: local z -> body x


def _sphere(r_m: float) -> tuple[GeomPart, ...]:
    return (GeomPart("sphere", (r_m,)),)


def _ellipsoid(dx_m: float, dy_m: float, dz_m: float) -> tuple[GeomPart, ...]:
    return (GeomPart("ellipsoid", (dx_m / 2, dy_m / 2, dz_m / 2)),)


def _box(dx_m: float, dy_m: float, dz_m: float) -> tuple[GeomPart, ...]:
    return (GeomPart("box", (dx_m / 2, dy_m / 2, dz_m / 2)),)


def _banana() -> tuple[GeomPart, ...]:
    """Five capsules (r 18.3 mm) whose axes follow a 0.09 m-radius arc lying flat on the table."""
    radius_m, tube_m, half_angle = 0.09, 0.0183, math.radians(51.0)
    angles = np.linspace(-half_angle, half_angle, 6)
    pts = np.stack([radius_m * np.sin(angles), radius_m * np.cos(angles) - radius_m, np.zeros(6)], axis=1)
    parts = []
    for a, b in zip(pts[:-1], pts[1:]):
        mid, d = (a + b) / 2, b - a
        half_len = float(np.linalg.norm(d) / 2)
        yaw = math.atan2(d[1], d[0])
        # local z -> body x (90 deg about y), then yaw about body z
        q_y = np.array(_quat_x90())
        q_z = np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])
        q = _quat_mul(q_z, q_y)
        parts.append(GeomPart("capsule", (tube_m, half_len), tuple(mid), tuple(q)))
    return tuple(parts)


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    import mujoco

    out = np.zeros(4)
    mujoco.mju_mulQuat(out, np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64))
    return out


def _mustard() -> tuple[GeomPart, ...]:
    """Bottle body 97x60x150 mm standing upright, with a cylindrical cap on top."""
    body = GeomPart("box", (0.0485, 0.030, 0.075))
    cap = GeomPart("cylinder", (0.016, 0.0125), (0.0, 0.0, 0.0875))
    return (body, cap)


def _pear() -> tuple[GeomPart, ...]:
    """Standing pear: a 33 mm-radius sphere, a 44x44x60 mm ellipsoid neck above it and a flattened base.

    Without the base (a 36 mm disc flush with the sphere's bottom) the centre of mass sits above the sphere's
    centre and the pear slowly topples over.
    """
    return (GeomPart("sphere", (0.033,)), GeomPart("ellipsoid", (0.022, 0.022, 0.030), (0.0, 0.0, 0.035)),
            GeomPart("cylinder", (0.018, 0.003), (0.0, 0.0, -0.030)))


def _screwdriver() -> tuple[GeomPart, ...]:
    """Lying flat along x: a 31 mm x 90 mm handle and a 6 mm x 120 mm shaft on the same axis."""
    handle = GeomPart("cylinder", (0.0155, 0.045), (-0.045, 0.0, 0.0), _quat_x90())
    shaft = GeomPart("cylinder", (0.003, 0.060), (0.060, 0.0, 0.0), _quat_x90())
    return (handle, shaft)


_MODELS: dict[str, tuple[float, tuple[GeomPart, ...]]] = {
    "apple": (0.068, _ellipsoid(0.0754, 0.075, 0.072)),
    "banana": (0.066, _banana()),
    "baseball": (0.148, _sphere(0.0366)),
    "cracker_box": (0.411, _box(0.160, 0.060, 0.210)),
    "foam_brick": (0.028, _box(0.078, 0.052, 0.051)),
    "golf_ball": (0.046, _sphere(0.02135)),
    "lemon": (0.029, _ellipsoid(0.0606, 0.0594, 0.053)),
    "mustard_bottle": (0.603, _mustard()),
    "orange": (0.049, _sphere(0.0365)),
    "pear": (0.049, _pear()),
    "peach": (0.033, _sphere(0.031)),
    "screwdriver": (0.098, _screwdriver()),
    "plum": (0.025, _ellipsoid(0.057, 0.055, 0.053)),
    "potted_meat_can": (0.370, _box(0.102, 0.060, 0.084)),
    "racquetball": (0.041, _sphere(0.0279)),
    "rubiks_cube": (0.094, _box(0.057, 0.057, 0.057)),
    "softball": (0.191, _sphere(0.048)),
    "strawberry": (0.018, _ellipsoid(0.055, 0.044, 0.044)),  # on its side: standing on its tip it topples
    "tennis_ball": (0.058, _sphere(0.0335)),
    "tomato_soup_can": (0.349, (GeomPart("cylinder", (0.034, 0.051)),)),
}


def _hull(points: np.ndarray) -> GeomPart:
    """A convex mesh part: the convex hull of ``points`` (N, 3), body frame, metres."""
    import trimesh

    hull = trimesh.Trimesh(np.asarray(points, dtype=np.float64)).convex_hull
    return GeomPart("mesh", vertices_m=np.asarray(hull.vertices), faces=np.asarray(hull.faces, dtype=np.int32))


def _sphere_points(centre: tuple[float, float, float], r_m: float, n: int = 200) -> np.ndarray:
    """``n`` points on a sphere (a Fibonacci lattice: deterministic, even)."""
    k = np.arange(n) + 0.5
    phi, theta = np.arccos(1 - 2 * k / n), math.pi * (1 + 5 ** 0.5) * k
    unit = np.stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)], axis=1)
    return np.asarray(centre) + r_m * unit


def _mustard_tapered() -> tuple[GeomPart, ...]:
    """The YCB mustard bottle's outline: a 97 x 60 mm body 100 mm tall, a shoulder tapering over 50 mm to
    50 x 40 mm, and the 32 mm cap (175 mm in all, as the box model): a grasp on the shoulder is a slanted,
    squeezable contact, not a flat face."""
    body = GeomPart("box", (0.0485, 0.030, 0.050), (0.0, 0.0, -0.025))
    lo = [(x, y, 0.025) for x in (-0.0485, 0.0485) for y in (-0.030, 0.030)]
    hi = [(x, y, 0.075) for x in (-0.025, 0.025) for y in (-0.020, 0.020)]
    cap = GeomPart("cylinder", (0.016, 0.0125), (0.0, 0.0, 0.0875))
    return (body, _hull(np.array(lo + hi)), cap)


def _strawberry_cone() -> tuple[GeomPart, ...]:
    """The YCB strawberry's cone (55 mm long, 44 mm wide) lying on its side along x: the hull of its 22 mm-radius
    shoulder and a 6 mm-radius tip; it rests on its sloping flank, so closing fingers push it along its axis."""
    pts = np.concatenate([_sphere_points((-0.0055, 0.0, 0.0), 0.022), _sphere_points((0.0215, 0.0, 0.0), 0.006, 60)])
    return (_hull(pts),)


# Shapes closer to the real objects where a primitive hides a failure mode (the realistic world's; the ideal
# world keeps the primitives above, so its episodes stay as they were)
_REALISTIC_SHAPES = {"mustard_bottle": _mustard_tapered, "strawberry": _strawberry_cone}
SHAPE_SETS = ("primitive", "realistic")


def builtin_catalogue(shapes: str = "primitive") -> dict[str, ObjectModel]:
    """The paper's 20 classes, keyed by snake_case category name, in :data:`CATEGORIES` order.

    ``shapes="realistic"`` replaces the primitives that hide a real failure mode (a tapered mustard bottle, a
    cone-shaped strawberry) with closer shapes; sizes and masses stay the YCB ones.
    """
    if shapes not in SHAPE_SETS:
        raise ValueError(f"shapes must be one of {SHAPE_SETS}, got {shapes!r}")
    out = {}
    for name in CATEGORIES:
        mass, parts = _MODELS[name]
        if shapes == "realistic" and name in _REALISTIC_SHAPES:
            parts = _REALISTIC_SHAPES[name]()
        out[name] = ObjectModel(name, mass, parts)
    return out


def part_volume_m3(part: GeomPart) -> float:
    """Volume of one part (cubic metres); used to split an object's mass over its parts."""
    s = part.size_m
    if part.kind == "sphere":
        return 4.0 / 3.0 * math.pi * s[0] ** 3
    if part.kind == "ellipsoid":
        return 4.0 / 3.0 * math.pi * s[0] * s[1] * s[2]
    if part.kind == "box":
        return 8.0 * s[0] * s[1] * s[2]
    if part.kind == "cylinder":
        return math.pi * s[0] ** 2 * 2.0 * s[1]
    if part.kind == "capsule":
        return math.pi * s[0] ** 2 * 2.0 * s[1] + 4.0 / 3.0 * math.pi * s[0] ** 3
    if part.kind == "mesh":
        import trimesh

        return float(abs(trimesh.Trimesh(part.vertices_m, part.faces, process=False).volume))
    raise ValueError(f"unknown part kind {part.kind!r}")
