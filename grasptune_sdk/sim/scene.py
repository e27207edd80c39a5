"""Builds and compiles one MuJoCo model: table, hand (:mod:`.hand`), one object, one occluder.

World frame = robot base frame: the table top is the plane ``z = 0`` and the workspace centre is the origin.
Physics options follow shared/specs/simulation.md section 8 (2 ms implicitfast, elliptic cone, impratio 10,
noslip 10): with MuJoCo's defaults 18 of the 20 classes creep out of the grasp.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ..types import BUILTIN_GRIPPER
from .catalogue import GeomPart, ObjectModel, part_volume_m3
from .hand import GROUP_OCCLUDER, GROUP_SCENE, hand_xml
from ..world_config import IDEAL, WorldConfig

TIMESTEP_S = 0.002
SUBSTEPS_PER_CONTROL = 5
TABLE_HALF_SIZE_M = (0.40, 0.40, 0.02)
TABLE_FRICTION = 0.8  # per-trial in a realistic world (physics_draw); rolling resistance per world (world_config)
PROPOSAL_MAX_SIZE = (640, 480)  # largest proposal-camera image (width, height) the offscreen buffer allows

_KIND = {
    "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
    "ellipsoid": mujoco.mjtGeom.mjGEOM_ELLIPSOID,
    "box": mujoco.mjtGeom.mjGEOM_BOX,
    "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
    "capsule": mujoco.mjtGeom.mjGEOM_CAPSULE,
    "mesh": mujoco.mjtGeom.mjGEOM_MESH,
}


def _base_xml(tactile_shape: tuple[int, int], grip_force_n: float, world: WorldConfig) -> str:
    w, h = PROPOSAL_MAX_SIZE
    tx, ty, tz = TABLE_HALF_SIZE_M
    # A world that draws the table's friction gives the table priority, so object-table contacts use the drawn
    # value instead of MuJoCo's default max() of the pair (which would let the object's friction win).
    priority = ' priority="2"' if world.table_friction_range is not None else ""
    gripper = world.gripper
    return f"""
<mujoco model="grasptune">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{TIMESTEP_S}" integrator="implicitfast" cone="elliptic" impratio="10" noslip_iterations="10"/>
  <statistic extent="1" center="0 0 0"/>
  <visual>
    <global offwidth="{w}" offheight="{h}"/>
    <map znear="0.005" zfar="3"/>
  </visual>
  <worldbody>
    <light pos="0 0 1.5" dir="0 0 -1" directional="true"/>
    <geom name="table" type="box" size="{tx} {ty} {tz}" pos="0 0 {-tz}" condim="6"{priority}
          friction="{TABLE_FRICTION} 0.005 {world.table_rolling_m:g}"
          group="{GROUP_SCENE}" rgba="0.75 0.7 0.6 1"/>
    <camera name="proposal" pos="0 0 1" xyaxes="1 0 0 0 1 0"/>
    <geom name="occluder" type="box" size="0.01 0.01 0.002" pos="0 0 -5" contype="0" conaffinity="0"
          group="{GROUP_OCCLUDER}" rgba="0.9 0.45 0.1 1"/>
  </worldbody>
  {hand_xml(tactile_shape, grip_force_n, gripper.spec, gripper.coupled)}
</mujoco>"""


def _add_part(spec: mujoco.MjSpec, body: mujoco.MjsBody, part: GeomPart, index: int, mass_kg: float) -> None:
    geom = body.add_geom()
    geom.name = f"object_{index}"
    geom.type = _KIND[part.kind]
    geom.pos = list(part.pos_m)
    geom.quat = list(part.quat_wxyz)
    geom.mass = mass_kg
    geom.condim = 4
    geom.friction = [0.9, 0.005, 0.0001]
    geom.group = GROUP_SCENE
    geom.rgba = [0.8, 0.25, 0.2, 1.0]
    if part.kind == "mesh":
        mesh = spec.add_mesh()
        mesh.name = f"object_mesh_{index}"
        mesh.uservert = np.asarray(part.vertices_m, dtype=np.float64).ravel().tolist()
        mesh.userface = np.asarray(part.faces, dtype=np.int32).ravel().tolist()
        # the native tactile sensor ignores mesh geoms without an SDF octree (reads a silent 0)
        mesh.needsdf = 1
        geom.meshname = mesh.name
    else:
        size = list(part.size_m) + [0.0] * (3 - len(part.size_m))
        geom.size = size


def build_model(obj: ObjectModel, tactile_shape: tuple[int, int], grip_force_n: float,
                world: WorldConfig = IDEAL) -> mujoco.MjModel:
    """Compile the scene for ``obj``; the object body is ``object`` with a free joint, resting pose set later.

    In a world that moves the centre of mass, the object body is compiled as not "simple": MuJoCo ties a
    simple body's inertial frame to its body frame and ignores later ``body_ipos`` edits.
    """
    spec = mujoco.MjSpec.from_string(_base_xml(tactile_shape, grip_force_n, world))
    body = spec.worldbody.add_body()
    body.name = "object"
    body.pos = [0.0, 0.0, 0.5]
    if world.com_offset_sd_m > 0:
        body.simple = 0
    body.add_freejoint()
    volumes = np.array([part_volume_m3(p) for p in obj.parts])
    for i, (part, vol) in enumerate(zip(obj.parts, volumes)):
        _add_part(spec, body, part, i, float(obj.mass_kg * vol / volumes.sum()))
    return spec.compile()


@dataclass(frozen=True)
class SceneIds:
    """Indices into a compiled model that the world uses every step."""

    mount_mocap: int
    hand_body: int
    finger_bodies: tuple[int, int]  # (left, right)
    object_body: int
    object_geoms: np.ndarray
    pad_geoms: tuple[int, int]
    hand_geoms: np.ndarray
    finger_link_geoms: np.ndarray  # colliding geoms of the fingers' weld bodies other than the pads
    table_geom: int
    occluder_geom: int
    hand_qpos: np.ndarray  # qpos addresses of hand_x, hand_y, hand_z, hand_yaw
    hand_dof: np.ndarray
    finger_qpos: tuple[int, int]
    finger_dof: tuple[int, int]
    object_qpos: int  # first of 7 (pos, quat wxyz)
    object_dof: int  # first of 6
    act_hand: np.ndarray  # actuator ids x, y, z, yaw
    act_fingers: tuple[int, int]
    tactile_sensors: tuple[int, int]
    wrist_camera: int
    proposal_camera: int

    @classmethod
    def of(cls, m: mujoco.MjModel) -> "SceneIds":
        def nid(kind: mujoco.mjtObj, name: str) -> int:
            i = mujoco.mj_name2id(m, kind, name)
            if i < 0:
                raise KeyError(name)
            return i

        B, G, J, A, S = (mujoco.mjtObj.mjOBJ_BODY, mujoco.mjtObj.mjOBJ_GEOM, mujoco.mjtObj.mjOBJ_JOINT,
                         mujoco.mjtObj.mjOBJ_ACTUATOR, mujoco.mjtObj.mjOBJ_SENSOR)
        obj = nid(B, "object")
        fingers = (nid(B, "finger_left"), nid(B, "finger_right"))
        hand = nid(B, "hand")
        hand_bodies = {hand, *fingers}
        hand_joints = [nid(J, n) for n in ("hand_x", "hand_y", "hand_z", "hand_yaw")]
        fj = (nid(J, "finger_left"), nid(J, "finger_right"))
        obj_joint = int(m.body_jntadr[obj])
        return cls(
            mount_mocap=int(m.body_mocapid[nid(B, "mount")]),
            hand_body=hand,
            finger_bodies=fingers,
            object_body=obj,
            object_geoms=np.flatnonzero(m.geom_bodyid == obj),
            pad_geoms=(nid(G, "pad_left"), nid(G, "pad_right")),
            hand_geoms=np.flatnonzero(np.isin(m.geom_bodyid, list(hand_bodies)) & (m.geom_contype > 0)),
            finger_link_geoms=_finger_link_geoms(m, (nid(G, "pad_left"), nid(G, "pad_right"))),
            table_geom=nid(G, "table"),
            occluder_geom=nid(G, "occluder"),
            hand_qpos=np.array([m.jnt_qposadr[j] for j in hand_joints]),
            hand_dof=np.array([m.jnt_dofadr[j] for j in hand_joints]),
            finger_qpos=(int(m.jnt_qposadr[fj[0]]), int(m.jnt_qposadr[fj[1]])),
            finger_dof=(int(m.jnt_dofadr[fj[0]]), int(m.jnt_dofadr[fj[1]])),
            object_qpos=int(m.jnt_qposadr[obj_joint]),
            object_dof=int(m.jnt_dofadr[obj_joint]),
            act_hand=np.array([nid(A, n) for n in ("hand_x", "hand_y", "hand_z", "hand_yaw")]),
            act_fingers=(nid(A, "finger_left"), nid(A, "finger_right")),
            tactile_sensors=(nid(S, "tactile_left"), nid(S, "tactile_right")),
            wrist_camera=nid(mujoco.mjtObj.mjOBJ_CAMERA, "wrist"),
            proposal_camera=nid(mujoco.mjtObj.mjOBJ_CAMERA, "proposal"),
        )


def _finger_link_geoms(m: mujoco.MjModel, pads: tuple[int, int]) -> np.ndarray:
    """Colliding geoms welded to a pad's body, the pads excluded (the finger links behind the pads)."""
    welds = m.body_weldid[m.geom_bodyid[list(pads)]]
    in_finger = np.isin(m.body_weldid[m.geom_bodyid], welds)
    colliding = (m.geom_contype | m.geom_conaffinity) > 0
    return np.flatnonzero(in_finger & colliding & ~np.isin(np.arange(m.ngeom), pads))


def pad_solref_tc_s(object_mass_kg: float, finger_mass_kg: float = 0.065) -> float:
    """Pad contact time constant scaled by the object's mass (shared/specs/simulation.md section 5).

    MuJoCo's soft contact works on accelerations, so a fixed time constant gives a 0.15 kg object ~1 mm of
    indentation but an 18 g strawberry ~4 mm; this keeps the indentation range similar across the catalogue.
    """
    inv_ref = 1.0 / 0.15 + 1.0 / finger_mass_kg
    return 0.01 * float(np.sqrt(inv_ref / (1.0 / object_mass_kg + 1.0 / finger_mass_kg)))


GRIPPER = BUILTIN_GRIPPER
