"""Built-in controllers: policies ``raw``, ``scripted`` and (when torch is installed) ``grasptune``."""

from grasptune_sdk import hookimpl
from grasptune_sdk.controllers import RawController, ScriptedController


@hookimpl
def grasptune_register(registry):
    registry.add("policy", RawController)
    registry.add("policy", ScriptedController)
    try:
        from grasptune_sdk.learn.policy import GraspTunePolicy
    except ImportError:  # the learning stack is not there yet, or torch is missing
        return
    registry.add("policy", GraspTunePolicy)
