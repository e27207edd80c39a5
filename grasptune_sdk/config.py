"""Where GraspTune finds large files. Nothing is ever downloaded at run time.

``models_dir()`` resolves, in order: an explicit path, ``$GRASPTUNE_MODELS``, then ``../shared/models``
next to the working directory (the developers' checkout layout). The folder is laid out like
``shared/models``: ``vgn/vgn_conv.pth``, ``contact_graspnet/current.pth``.
"""

from __future__ import annotations

import os
from pathlib import Path

from .errors import InvalidInputError

ENV_MODELS = "GRASPTUNE_MODELS"


def models_dir(explicit: str | os.PathLike[str] | None = None) -> Path:
    """The models folder; raises :class:`InvalidInputError` naming what was tried."""
    tried = []
    for cand in (explicit, os.environ.get(ENV_MODELS), Path.cwd().parent / "shared" / "models"):
        if not cand:
            continue
        p = Path(cand).expanduser()
        tried.append(str(p))
        if p.is_dir():
            return p
    raise InvalidInputError(
        "models", ", ".join(tried) or "nothing", "an existing folder",
        hint=f"pass --weights/--models or set ${ENV_MODELS} to a folder laid out like shared/models",
    )


def model_file(relative: str, explicit: str | os.PathLike[str] | None = None) -> Path:
    """A file inside the models folder, or ``explicit`` when that is itself a file."""
    if explicit and Path(explicit).is_file():
        return Path(explicit)
    if explicit and not Path(explicit).is_dir():
        raise InvalidInputError("weights", str(explicit), "an existing checkpoint file or models folder")
    path = models_dir(explicit) / relative
    if not path.is_file():
        raise InvalidInputError("weights", str(path), "an existing checkpoint file")
    return path
