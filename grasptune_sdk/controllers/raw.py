"""The ``raw`` controller: close from the nominal proposal with no refinement."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from ..protocols import PolicyOutput
from ..types import GraspProposal


class RawController:
    """Executes the proposal as given: approach, close, lift, hold; no refinement tick."""

    name: ClassVar[str] = "raw"
    refines: ClassVar[bool] = False

    def reset(self, proposal: GraspProposal) -> None:
        pass

    def act(self, obs) -> PolicyOutput:
        return PolicyOutput(np.zeros(4))
