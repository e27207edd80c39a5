"""Gymnasium environments on the deployed refinement loop (optional extra ``gym``).

Importing this package registers the ids below with Gymnasium; ``gymnasium.make`` can also import it itself::

    import gymnasium as gym
    env = gym.make("grasptune_sdk.envs:GraspTune/Refine-v0", classes=("apple", "lemon"), tactile_shape=(100, 175))

============================  =====================================================================
``GraspTune/Refine-v0``       oracle proposals (30 mm / 15 deg error), no occlusion, all 20 classes
``GraspTune/RefineVGN-v0``    VGN proposals (needs the ``vgn`` extra's open3d and the shipped weights)
============================  =====================================================================

Every option of :class:`~grasptune_sdk.envs.options.RefineEnvOptions` is a ``gym.make`` keyword.
"""

from __future__ import annotations

from ..errors import MissingDependencyError

ENV_IDS = ("GraspTune/Refine-v0", "GraspTune/RefineVGN-v0")
ENTRY_POINT = "grasptune_sdk.envs.refine:RefineGymEnv"


def register_envs() -> None:
    """Register :data:`ENV_IDS` with Gymnasium (idempotent; also the ``gymnasium.envs`` entry point)."""
    try:
        from gymnasium.envs.registration import register, registry
    except ImportError as exc:  # pragma: no cover - gymnasium is in the gym and dev extras
        raise MissingDependencyError("gymnasium", "gym", "The GraspTune Gymnasium environment") from exc
    defaults = {"GraspTune/Refine-v0": {}, "GraspTune/RefineVGN-v0": {"generator": "vgn"}}
    for env_id, kwargs in defaults.items():
        if env_id not in registry:
            register(id=env_id, entry_point=ENTRY_POINT, kwargs=kwargs)


register_envs()

__all__ = ["ENV_IDS", "register_envs"]
