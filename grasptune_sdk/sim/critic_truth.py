"""What a privileged critic sees: sim truth about the object relative to the hand, for Stage III's value only.

An asymmetric actor-critic (the actor on the deployable observation, the critic on extra simulator truth) is
one of issue 11's candidates for PPO fine-tuning where episodes fail: the value of a state depends on where
the object really is, how slippery and how heavy it is, which the observation shows only in part, so a critic
that reads them gives lower-variance advantages. The actor never reads these features, and the critic is not
part of the deployed checkpoint.

:func:`critic_features` returns a fixed-length float32 vector (:data:`CRITIC_FEATURES` names its entries),
each entry scaled to about unit range:

* the object's centre of mass in the *current* TCP frame (x across the pad, y the closing axis, z the
  approach), over 30 mm;
* what is left of the lateral correction the true geometry asks for, as far as the envelope allows it
  (``lateral_target_m``, which clips the target to the envelope, minus the current lateral residual), over the
  envelope's lateral limit; zeros when too little of the object lies in the pads' band for a target (how far
  the object lies past the envelope shows in the centre-of-mass entries);
* the object's sliding friction coefficient, its mass over 0.5 kg;
* whether each finger touches the object (0 / 1), and the object's rise above its rest height over 5 cm.
"""

from __future__ import annotations

import numpy as np

from ..envelope import EnvelopeBounds
from ..types import GraspProposal
from .teacher import lateral_target_m

CRITIC_FEATURES = ("com_x", "com_y", "com_z", "left_to_correct_x", "left_to_correct_y", "friction", "mass",
                   "contact_left", "contact_right", "rise")
COM_SCALE_M = 0.03
MASS_SCALE_KG = 0.5
RISE_SCALE_M = 0.05


def critic_features(world, proposal: GraspProposal, residual: np.ndarray, bounds: EnvelopeBounds) -> np.ndarray:
    """The privileged critic's input (len(CRITIC_FEATURES),) float32 at the world's current state.

    ``world`` is a :class:`~grasptune_sdk.sim.SimWorld` with an episode running, ``proposal`` the executed
    proposal, ``residual`` the envelope's current residual ``(x_m, y_m, z_m, yaw_rad)``, ``bounds`` its limits.
    """
    truth = world.privileged()
    tcp = world.arm.tcp_pose()
    com_tcp_m = (np.asarray(truth.object_com_base, dtype=np.float64) - tcp[:3, 3]) @ tcp[:3, :3]
    target = lateral_target_m(world.object_points_base(), proposal, world.gripper.spec, bounds)
    to_correct = np.zeros(2) if target is None else (target - np.asarray(residual[:2], dtype=np.float64))
    scene = world.scene
    return np.concatenate([
        com_tcp_m / COM_SCALE_M,
        to_correct / bounds.lateral_m,
        [scene.friction, scene.mass_kg / MASS_SCALE_KG, float(truth.contact_left), float(truth.contact_right),
         truth.height_above_rest_m / RISE_SCALE_M],
    ]).astype(np.float32)
