"""Built-in controllers: ``raw`` (no refinement) and ``scripted`` (the tactile demonstrator).

The learned ``grasptune`` policy lives in :mod:`grasptune_sdk.learn.policy` (it imports torch).
"""

from .raw import RawController
from .scripted import ScriptedConfig, ScriptedController

__all__ = ["RawController", "ScriptedController", "ScriptedConfig"]
