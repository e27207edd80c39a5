"""Which object categories a run can use, without building a world."""

from __future__ import annotations

from pathlib import Path

from ..errors import InvalidInputError

MESH_SUFFIXES = (".obj", ".stl")


def available_categories(objects_dir: str | None) -> list[str]:
    """The built-in catalogue, or every ``<category>.obj|.stl`` in ``objects_dir``."""
    if objects_dir is None:
        from ..sim import CATEGORIES

        return list(CATEGORIES)
    folder = Path(objects_dir)
    if not folder.is_dir():
        raise InvalidInputError("objects", str(folder), "an existing folder of <category>.obj or .stl meshes")
    names = sorted(p.stem for p in folder.iterdir() if p.suffix.lower() in MESH_SUFFIXES)
    if not names:
        raise InvalidInputError("objects", str(folder), "a folder holding at least one .obj or .stl mesh")
    return names
