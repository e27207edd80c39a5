"""GraspTune: tactile-driven execution refinement of visual grasp proposals.

Public API::

    from grasptune_sdk import Refiner, GraspProposal
"""

from .errors import GraspTuneError, InvalidInputError, ProposalError
from .hookspecs import hookimpl
from .refiner import Refiner, StepResult
from .types import BUILTIN_GRIPPER, GraspProposal, GripperSpec, Outcome, Phase, StepRecord

__version__ = "0.1.0"

__all__ = [
    "BUILTIN_GRIPPER",
    "GraspProposal",
    "GraspTuneError",
    "GripperSpec",
    "InvalidInputError",
    "Outcome",
    "Phase",
    "ProposalError",
    "Refiner",
    "StepResult",
    "StepRecord",
    "hookimpl",
    "__version__",
]
