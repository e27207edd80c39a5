"""MJCF of the simulated parallel-jaw hand, built from :data:`grasptune_sdk.types.BUILTIN_GRIPPER`.

Frames. The ``hand`` body origin **is the canonical TCP** (midpoint of the two pad centres when both fingers are
open by the same amount; +z approach, +y from the left to the right finger). It hangs from a mocap body
``mount`` through slide joints x, y, z and a hinge about z, all in the mount frame, so that
``T_base_hand = T_base_mount @ trans(x, y, z) @ rot_z(yaw)``: ``move_free`` re-places the mount at any 6-DoF
pose and the TCP servo only ever needs translations and a yaw about the approach (what residuals command).

Fingers slide along -y (left) and +y (right); joint value = that finger's half-opening, so the opening
between the two pad faces is ``q_left + q_right``. Pad faces sit at ``y = -q_left`` and ``y = +q_right``.
Each finger carries a colliding 20x35x2 mm pad box (priority 1, condim 4) and, coincident with it, a
non-colliding builtin ``plate`` mesh whose vertices are the taxels of the native ``<tactile>`` sensor.

Geom groups: 0 scene, 1 hand (seen by the wrist camera only), 2 tactile plates (never drawn),
3 occluders (proposal cameras only).
"""

from __future__ import annotations

import math

from ..types import BUILTIN_GRIPPER, GripperSpec

GROUP_SCENE, GROUP_HAND, GROUP_PLATE, GROUP_OCCLUDER = 0, 1, 2, 3

# Servo gains and masses: shared/specs/simulation.md section 8 (measured to hold all 20 classes).
SLIDE_KP, SLIDE_KV, SLIDE_ARMATURE = 4000.0, 200.0, 0.1
YAW_KP, YAW_KV, YAW_ARMATURE = 50.0, 2.0, 0.01
FINGER_KP, FINGER_KV, FINGER_DAMPING, FINGER_ARMATURE = 2000.0, 20.0, 5.0, 0.01
FINGER_MASS_KG = 0.055  # + armature 0.01 = the 0.065 kg effective finger mass of the pad solref scaling
HAND_MASS_KG = 0.5
SLIDE_RANGE_M = 0.30  # how far the TCP may servo from the mount pose (lift + envelope fit easily)
WRIST_CAMERA_FOVY_DEG = 60.0
PAD_THICKNESS_M = 0.002
COUPLING = '<equality><joint name="finger_coupling" joint1="finger_right" joint2="finger_left" polycoef="0 1 0 0 0"/></equality>'


def hand_xml(tactile_shape: tuple[int, int], grip_force_n: float, gripper: GripperSpec = BUILTIN_GRIPPER,
             coupled: bool = False) -> str:
    """The ``mount``/``hand``/finger bodies (worldbody children) as an MJCF fragment.

    ``coupled`` ties the two finger joints together (``q_right = q_left``), as a parallel gripper's linkage
    does: the finger that touches first pushes the object toward the centre instead of waiting for the other.
    """
    half_w, half_l = gripper.pad_width_m / 2, gripper.pad_length_m / 2
    tip_z, palm_z = gripper.pad_offset_m, -gripper.palm_to_pad_centre_m
    finger_half_z = (tip_z - palm_z) / 2
    finger_mid_z = (tip_z + palm_z) / 2
    fth = gripper.finger_thickness_m
    q_max = gripper.max_opening_m / 2
    palm_half_y = q_max + PAD_THICKNESS_M + fth + 0.004
    fingers = []
    for side, sign in (("left", -1.0), ("right", 1.0)):
        # plate local x -> hand x (rows), local y -> hand +/-z, local -z face (the taxels) -> toward the object
        xyaxes = "1 0 0 0 0 1" if side == "left" else "1 0 0 0 0 -1"
        fingers.append(f"""
      <body name="finger_{side}" gravcomp="1">
        <joint name="finger_{side}" type="slide" axis="0 {sign:g} 0" range="0 {q_max:.6f}" limited="true"
               damping="{FINGER_DAMPING}" armature="{FINGER_ARMATURE}"/>
        <inertial pos="0 {sign * 0.007:.4f} {finger_mid_z:.5f}" mass="{FINGER_MASS_KG}" diaginertia="2e-5 2e-5 5e-6"/>
        <geom name="pad_{side}" type="box" size="{half_w:.5f} {PAD_THICKNESS_M / 2:.5f} {half_l:.5f}"
              pos="0 {sign * PAD_THICKNESS_M / 2:.5f} 0" priority="1" condim="4" group="{GROUP_HAND}"
              solimp="0.9 0.95 0.001" solref="0.01 1" friction="0.9 0.005 0.0001" rgba="0.15 0.15 0.15 1"/>
        <geom name="plate_{side}" type="mesh" mesh="taxels" contype="0" conaffinity="0" group="{GROUP_PLATE}"
              pos="0 {sign * PAD_THICKNESS_M / 2:.5f} 0" xyaxes="{xyaxes}" mass="0"/>
        <geom name="finger_{side}" type="box" size="{half_w + 0.001:.5f} {fth / 2:.5f} {finger_half_z:.5f}"
              pos="0 {sign * (PAD_THICKNESS_M + fth / 2):.5f} {finger_mid_z:.5f}" group="{GROUP_HAND}"
              rgba="0.6 0.6 0.65 1"/>
      </body>""")
    rows, cols = tactile_shape
    return f"""
  <asset>
    <mesh name="taxels" builtin="plate" params="{rows} {cols}" scale="{half_w:.5f} {half_l:.5f} {PAD_THICKNESS_M / 2:.5f}"/>
  </asset>
  <worldbody>
    <body name="mount" mocap="true" pos="0 0 0.45" quat="0 1 0 0">
      <body name="hand" gravcomp="1">
        <joint name="hand_x" type="slide" axis="1 0 0" range="-{SLIDE_RANGE_M} {SLIDE_RANGE_M}" armature="{SLIDE_ARMATURE}"/>
        <joint name="hand_y" type="slide" axis="0 1 0" range="-{SLIDE_RANGE_M} {SLIDE_RANGE_M}" armature="{SLIDE_ARMATURE}"/>
        <joint name="hand_z" type="slide" axis="0 0 1" range="-{SLIDE_RANGE_M} {SLIDE_RANGE_M}" armature="{SLIDE_ARMATURE}"/>
        <joint name="hand_yaw" type="hinge" axis="0 0 1" range="-{math.pi:.6f} {math.pi:.6f}" armature="{YAW_ARMATURE}"/>
        <inertial pos="0 0 {palm_z - 0.02:.4f}" mass="{HAND_MASS_KG}" diaginertia="1e-3 1e-3 1e-3"/>
        <geom name="palm" type="box" size="0.025 {palm_half_y:.4f} 0.015" pos="0 0 {palm_z - 0.015:.4f}"
              group="{GROUP_HAND}" rgba="0.3 0.3 0.35 1"/>
        <geom name="wrist" type="cylinder" size="0.035 0.03" pos="0 0 {palm_z - 0.06:.4f}" group="{GROUP_HAND}"
              rgba="0.3 0.3 0.35 1"/>
        <camera name="wrist" pos="0 0 {palm_z - 0.0005:.4f}" xyaxes="0 1 0 1 0 0" fovy="{WRIST_CAMERA_FOVY_DEG}"/>
        {''.join(fingers)}
      </body>
    </body>
  </worldbody>
  <contact>
    <exclude body1="finger_left" body2="finger_right"/>
  </contact>
  {COUPLING if coupled else ""}
  <actuator>
    <position name="hand_x" joint="hand_x" kp="{SLIDE_KP}" kv="{SLIDE_KV}" ctrlrange="-{SLIDE_RANGE_M} {SLIDE_RANGE_M}"/>
    <position name="hand_y" joint="hand_y" kp="{SLIDE_KP}" kv="{SLIDE_KV}" ctrlrange="-{SLIDE_RANGE_M} {SLIDE_RANGE_M}"/>
    <position name="hand_z" joint="hand_z" kp="{SLIDE_KP}" kv="{SLIDE_KV}" ctrlrange="-{SLIDE_RANGE_M} {SLIDE_RANGE_M}"/>
    <position name="hand_yaw" joint="hand_yaw" kp="{YAW_KP}" kv="{YAW_KV}" ctrlrange="-{math.pi:.6f} {math.pi:.6f}"/>
    <position name="finger_left" joint="finger_left" kp="{FINGER_KP}" kv="{FINGER_KV}" ctrlrange="0 {q_max:.6f}"
              forcelimited="true" forcerange="-{grip_force_n:g} {grip_force_n:g}"/>
    <position name="finger_right" joint="finger_right" kp="{FINGER_KP}" kv="{FINGER_KV}" ctrlrange="0 {q_max:.6f}"
              forcelimited="true" forcerange="-{grip_force_n:g} {grip_force_n:g}"/>
  </actuator>
  <sensor>
    <tactile name="tactile_left" geom="plate_left" mesh="taxels"/>
    <tactile name="tactile_right" geom="plate_right" mesh="taxels"/>
  </sensor>
"""
