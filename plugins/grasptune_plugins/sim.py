"""Built-in simulation components: arm ``mujoco``, tactile ``sim-indentation``, proposal ``oracle``."""

from grasptune_sdk import hookimpl


@hookimpl
def grasptune_register(registry):
    pass
