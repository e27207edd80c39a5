from grasptune_plugins.hw_run import run  # noqa: F401
