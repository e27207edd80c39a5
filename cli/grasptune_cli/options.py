"""Option types shared by the commands: each flag's parsing and checking, written once.

Every function raises :class:`~grasptune_sdk.errors.InvalidInputError` naming the flag and what it accepts,
which :func:`.output.user_errors` prints as one line.
"""

from __future__ import annotations

from typing import Optional

from grasptune_sdk.errors import InvalidInputError


def floats(field: str, text: str) -> tuple[float, ...]:
    """``0,0.2,0.4`` -> (0.0, 0.2, 0.4)."""
    try:
        return tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise InvalidInputError(field, text, "comma-separated numbers, e.g. 0,0.2,0.4") from None


def ints(field: str, text: str) -> tuple[int, ...]:
    """``0,1,2`` -> (0, 1, 2)."""
    try:
        return tuple(int(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise InvalidInputError(field, text, "comma-separated integers, e.g. 0,1,2") from None


def names(text: Optional[str]) -> Optional[tuple[str, ...]]:
    """Comma-separated names (None stays None: the preset's default)."""
    return None if text is None else tuple(c.strip() for c in text.split(",") if c.strip())


def classes(text: str, objects_dir: Optional[str]) -> tuple[str, ...]:
    """``all`` or comma-separated object categories of the catalogue (or of ``objects_dir``)."""
    from grasptune_sdk.bench.categories import available_categories

    available = available_categories(objects_dir)
    if text == "all":
        return tuple(available)
    wanted = tuple(c.strip() for c in text.split(",") if c.strip())
    unknown = [c for c in wanted if c not in available]
    if unknown or not wanted:
        raise InvalidInputError("classes", ",".join(unknown) or text, f"'all' or names from: {', '.join(available)}")
    return wanted


def tactile_shape(text: str) -> tuple[int, int]:
    """``--tactile-res 200x350`` -> (200, 350) taxels per pad."""
    try:
        rows, cols = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise InvalidInputError("tactile-res", text, "200x350 or 100x175") from None
    return rows, cols


def require_sim_generator(registry, name: str, field: str) -> None:
    """Fail with a message naming ``field`` unless ``name`` is a registered generator that runs in simulation
    (a :class:`~grasptune_sdk.protocols.SimProposalAdapter`: checked on the class, nothing is built)."""
    if not callable(getattr(registry.get("proposal", name), "propose_sim", None)):
        raise InvalidInputError(field, name, "a generator that runs in simulation (has propose_sim), "
                                "e.g. oracle, antipodal, vgn")


def generator_names(text: str, field: str = "generators") -> tuple[str, ...]:
    """Comma-separated proposal generators, each registered and runnable in simulation."""
    from grasptune_sdk.plugins import build_registry

    found = tuple(n.strip() for n in text.split(",") if n.strip())
    if not found:
        raise InvalidInputError(field, text, "a comma-separated list, e.g. oracle or oracle,vgn")
    registry = build_registry()
    for name in found:
        require_sim_generator(registry, name, field)
    return found


def sim_tactile(name: str) -> str:
    """``--tactile NAME``: a registered simulated tactile backend (one built on the simulated world)."""
    from grasptune_sdk.plugins import build_registry

    registry = build_registry()
    sims = sorted(c.name for c in registry.components() if c.kind == "tactile" and "world" in getattr(c.cls, "resources", ()))
    if name not in sims:
        raise InvalidInputError("tactile", name, "a simulated tactile backend: " + ", ".join(sims))
    return name
