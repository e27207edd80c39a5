"""Built-in proposal adapters: ``vgn``, ``contact-graspnet``, ``graspnet``, ``anygrasp``, ``antipodal``.

Each adapter module exposes ``register(registry)``; the hook below calls them. Heavy imports (torch,
open3d) happen only inside adapter methods, so listing plugins stays fast.
"""

from __future__ import annotations

import importlib

from grasptune_sdk import hookimpl

ADAPTER_MODULES = (
    "grasptune_plugins.proposals.antipodal",
    "grasptune_plugins.proposals.vgn",
    "grasptune_plugins.proposals.contact_graspnet",
    "grasptune_plugins.proposals.graspnet",
    "grasptune_plugins.proposals.anygrasp",
)


@hookimpl
def grasptune_register(registry) -> None:
    for name in ADAPTER_MODULES:
        importlib.import_module(name).register(registry)
