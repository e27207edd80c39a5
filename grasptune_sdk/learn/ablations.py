"""The paper's component ablations (Table "Component ablation") as configuration switches.

===========================  ====================================================================
name                         what changes (everything else, budgets included, stays the same)
===========================  ====================================================================
full                         the full model
no-semantic                  no contact queries / cross-attention / gate and no contact-query head
                             (``L_sem`` off): Z comes from the modality summaries, FiLM and history
no-tactile                   tactile maps zeroed and tactile-derived state/history entries masked, in
                             training and deployment alike (depth, TCP pose, finger state retained)
no-privileged                ``beta_p = 0``: no privileged-cue reconstruction
no-action-conditioning       the contact-query head does not see the H=4 action chunk
bc-ppo                       Stage III warm start from a single-step BC actor on the demonstrated
                             actions (no diffusion teacher, no chunk head), then PPO
no-adaptation                deploy the Stage II diffusion policy (DDIM) without PPO
no-pretraining               no Stage II and no warm start: PPO from a freshly initialised actor
===========================  ====================================================================
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

from ..errors import InvalidInputError


@dataclass(frozen=True)
class Ablation:
    name: str = "full"
    use_semantic: bool = True
    mask_tactile: bool = False
    beta_c: float = 0.05
    beta_p: float = 0.10
    action_conditioning: bool = True
    warm_start: str = "diffusion"  # "diffusion" | "bc" | "none"
    adapt: bool = True  # False: the final policy is the Stage II diffusion policy

    @property
    def needs_stage2(self) -> bool:
        return self.warm_start == "diffusion" or not self.adapt

    def to_dict(self) -> dict:
        return asdict(self)


_FULL = Ablation()
ABLATIONS: dict[str, Ablation] = {
    "full": _FULL,
    "no-semantic": replace(_FULL, name="no-semantic", use_semantic=False),
    "no-tactile": replace(_FULL, name="no-tactile", mask_tactile=True),
    "no-privileged": replace(_FULL, name="no-privileged", beta_p=0.0),
    "no-action-conditioning": replace(_FULL, name="no-action-conditioning", action_conditioning=False),
    "bc-ppo": replace(_FULL, name="bc-ppo", warm_start="bc"),
    "no-adaptation": replace(_FULL, name="no-adaptation", adapt=False),
    "no-pretraining": replace(_FULL, name="no-pretraining", warm_start="none"),
}


def get_ablation(ablation: str | Ablation | None) -> Ablation:
    """``None`` -> the full model; a name from :data:`ABLATIONS`; or an :class:`Ablation` as is."""
    if ablation is None:
        return _FULL
    if isinstance(ablation, Ablation):
        return ablation
    if ablation not in ABLATIONS:
        raise InvalidInputError("ablation", ablation, ", ".join(ABLATIONS))
    return ABLATIONS[ablation]
