"""MuJoCo simulation backend: the world, its arm/tactile/camera backends, objects, oracle and hold judge.

``MUJOCO_GL`` must name a headless backend before mujoco is first imported; this package sets ``egl`` (and one
llvmpipe thread per process) when the variable is unset, so import it before anything that imports mujoco.
"""

import os as _os

_os.environ.setdefault("MUJOCO_GL", "egl")
_os.environ.setdefault("LP_NUM_THREADS", "1")

from .catalogue import CATEGORIES, GeomPart, ObjectModel, builtin_catalogue  # noqa: E402
from .depth import ProposalViews  # noqa: E402
from .judge import PrivilegedState  # noqa: E402
from .screen import ScreenResult  # noqa: E402
from .world import EpisodeSpec, SceneInfo, SimWorld  # noqa: E402

__all__ = [
    "CATEGORIES", "EpisodeSpec", "GeomPart", "ObjectModel", "PrivilegedState", "ProposalViews", "SceneInfo",
    "ScreenResult", "SimWorld", "builtin_catalogue",
]
