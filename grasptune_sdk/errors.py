"""Typed errors. Every error a user can cause names the field and the accepted range.

The CLI turns any :class:`GraspTuneError` into a one-line message and a non-zero exit code,
so none of these should ever reach a user as a traceback.
"""

from __future__ import annotations


class GraspTuneError(Exception):
    """Base class of every error GraspTune raises on purpose."""


class InvalidInputError(GraspTuneError, ValueError):
    """A value given to GraspTune is outside what it accepts.

    ``field`` names the offending input and ``accepted`` describes the accepted range, so the
    message reads ``width_m: got 0.3, accepted (0, 0.116]``.
    """

    def __init__(self, field: str, got: object, accepted: str, hint: str = "") -> None:
        self.field = field
        self.got = got
        self.accepted = accepted
        msg = f"{field}: got {got!r}, accepted {accepted}"
        if hint:
            msg += f" ({hint})"
        super().__init__(msg)


class ProposalError(InvalidInputError):
    """A :class:`~grasptune_sdk.types.GraspProposal` failed validation."""


class NoGraspError(InvalidInputError):
    """The object has no grasp that fits the gripper (a 97 mm softball in an 85 mm gripper): no proposal, not a bug."""


class PluginError(GraspTuneError):
    """A plugin is missing, broken, or its optional dependency is not installed."""


class MissingDependencyError(PluginError, ImportError):
    """An optional vendor package is needed; the message says what to install."""

    def __init__(self, package: str, extra: str, purpose: str) -> None:
        self.package = package
        self.extra = extra
        super().__init__(
            f"{purpose} needs the '{package}' package: pip install 'grasptune[{extra}]'"
        )


class HardwareError(GraspTuneError):
    """A device could not be reached, or reported a fault."""


class CheckpointError(GraspTuneError):
    """A checkpoint is from another version or architecture, or is unreadable."""


class ResultsDirError(GraspTuneError):
    """An output directory holds a different run's results."""
