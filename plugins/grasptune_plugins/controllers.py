"""Built-in controllers: policies ``raw``, ``scripted`` and ``grasptune``."""

from grasptune_sdk import hookimpl


@hookimpl
def grasptune_register(registry):
    pass
