"""Which run option becomes which component option: the one place eval, collect and train map their flags.

Every component is built with :meth:`~grasptune_sdk.plugins.Registry.make`; this module only says what its
options are. A run flag is offered under one option name (``--weights`` as ``weights``, ``--noise-mm`` as
``noise_mm``, ``--oracle-error`` as ``error``, ``--checkpoint`` as ``checkpoint_path``) to the components
whose options dataclass has that field. A flag that was set but that no chosen component takes is an
error naming the flag, so ``--weights`` never goes silently unused.
"""

from __future__ import annotations

from typing import Any

from ..component_options import field_names
from ..errors import InvalidInputError

GENERATOR_FLAGS = (("weights", "weights", "weights"), ("noise_mm", "noise_mm", "noise-mm"),
                   ("noise_deg", "noise_deg", "noise-deg"), ("oracle_error", "error", "oracle-error"))
"""(config field, generator option, CLI flag): what ``grasptune eval`` offers each proposal generator."""


def offered(registry, kind: str, name: str, values: dict[str, Any]) -> dict[str, Any]:
    """The entries of ``values`` (option name -> value; None = not set) that ``kind`` ``name`` takes."""
    fields = field_names(registry.options(kind, name))
    return {k: v for k, v in values.items() if v is not None and k in fields}


def generator_options(registry, config, name: str) -> dict[str, Any]:
    """The options of generator ``name`` in an eval run (``config``: an :class:`~.config.EvalConfig`)."""
    return offered(registry, "proposal", name, {opt: getattr(config, f) for f, opt, _ in GENERATOR_FLAGS})


def check_generator_flags(registry, config) -> None:
    """Refuse a set flag that none of the run's generators takes (e.g. ``--weights`` with only the oracle)."""
    for f, opt, flag in GENERATOR_FLAGS:
        value = getattr(config, f)
        if value in (None, 0.0):
            continue
        if not any(opt in field_names(registry.options("proposal", g)) for g in config.generators):
            raise InvalidInputError(flag, value, f"a generator that takes {opt!r}; none of "
                                    f"{', '.join(config.generators)} does")


def policy_options(registry, name: str, checkpoint: str | None) -> dict[str, Any]:
    """The options of policy ``name``: its checkpoint, when one is given (an error if it takes none)."""
    if checkpoint is None:
        return {}
    if "checkpoint_path" not in field_names(registry.options("policy", name)):
        raise InvalidInputError("checkpoint", checkpoint, f"no checkpoint: policy {name!r} takes none")
    return {"checkpoint_path": checkpoint}
