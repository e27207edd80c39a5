"""From what a user asked for (protocol, preset, explicit sizes) to a complete :class:`EvalConfig`.

Explicit values win over the preset; without a preset the historical defaults apply (all classes, 0 %
occlusion, 5 trials). Protocol defaults: generator ``oracle`` for main and ``vgn`` for heldout / ablation
(the paper's GraspNet cannot run here); controllers ``raw,scripted`` / ``raw,grasptune`` / ``raw`` plus every
ablation variant as ``grasptune:<variant>``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..errors import InvalidInputError
from .categories import available_categories
from .config import LEARNED_POLICY, PROTOCOLS, EvalConfig, TrainSpec
from .plan import HELDOUT_FOLDS, ablation_labels, split_label
from .presets import SMOKE_CLASSES, preset_size

DEFAULT_GENERATOR = {"main": ("oracle",), "heldout": ("vgn",), "ablation": ("vgn",)}
DEFAULT_CONTROLLERS = {"main": ("raw", "scripted"), "heldout": ("raw", LEARNED_POLICY)}


@dataclass(frozen=True)
class Request:
    """The user's choices; ``None`` means "not given" (the preset or the protocol default decides)."""

    protocol: str = "main"
    preset: str | None = None
    generators: tuple[str, ...] | None = None
    controllers: tuple[str, ...] | None = None
    classes: tuple[str, ...] | None = None  # None = preset / all
    occlusions: tuple[float, ...] | None = None
    trials: int | None = None
    seeds: tuple[int, ...] = (0,)
    folds: tuple[str, ...] | None = None
    ablations: tuple[str, ...] | None = None
    train_preset: str | None = None
    data_dir: str | None = None
    objects_dir: str | None = None


def _variants(req: Request) -> tuple[str, ...]:
    """Variants to train: ``--ablations``, else those named in ``--controllers``, else all of them."""
    from ..learn.ablations import ABLATIONS

    named = tuple(v for v in (split_label(c)[1] for c in req.controllers or ()) if v)
    if req.ablations and named and set(named) != set(req.ablations):
        raise InvalidInputError("ablations", ",".join(req.ablations), f"the variants named in --controllers ({','.join(named)})")
    names = req.ablations or named or tuple(ABLATIONS)
    unknown = [v for v in names if v not in ABLATIONS]
    if unknown:
        raise InvalidInputError("ablations", ",".join(unknown), ", ".join(ABLATIONS))
    return names


def _folds(req: Request, n_classes: int | None) -> dict[str, tuple[str, ...]]:
    names = req.folds or tuple(HELDOUT_FOLDS)
    unknown = [f for f in names if f not in HELDOUT_FOLDS]
    if unknown:
        raise InvalidInputError("folds", ",".join(unknown), "A, B, C, D (comma-separated)")
    folds = {}
    for f in names:
        members = HELDOUT_FOLDS[f]
        if req.classes is not None:
            members = tuple(c for c in members if c in req.classes)
        elif n_classes is not None:
            members = members[:n_classes]
        if members:
            folds[f] = members
    if not folds:
        raise InvalidInputError("classes", ",".join(req.classes or ()), "members of the chosen held-out folds")
    return folds


def _main_classes(req: Request, n_classes: int | None) -> tuple[str, ...]:
    if req.classes is not None:
        return req.classes
    available = available_categories(req.objects_dir)
    if n_classes is None:
        return tuple(available)
    smoke = tuple(c for c in SMOKE_CLASSES if c in available)
    return (smoke if len(smoke) >= n_classes else tuple(available))[:n_classes]


def _check_labels(protocol: str, controllers: tuple[str, ...]) -> None:
    for label in controllers:
        policy, variant = split_label(label)
        if variant is not None and (protocol != "ablation" or policy != LEARNED_POLICY):
            raise InvalidInputError("controllers", label, "policy names; 'grasptune:<variant>' only with --protocol ablation")


def build_config(req: Request, run_dir: Path, **rest) -> EvalConfig:
    """The run's configuration; ``rest`` passes the remaining :class:`EvalConfig` fields through."""
    if req.protocol not in PROTOCOLS:
        raise InvalidInputError("protocol", req.protocol, " | ".join(PROTOCOLS))
    size = preset_size(req.preset, req.protocol) if req.preset else None
    if req.protocol != "main" and req.objects_dir:
        raise InvalidInputError("objects", req.objects_dir, "none: heldout/ablation use the built-in 20-class catalogue")
    n_classes = size.n_classes if size else None
    train = None
    if req.protocol != "main":
        train_preset = req.train_preset or (size.train_preset if size else "default")
        data = Path(req.data_dir) if req.data_dir else Path(run_dir) / "demos"
        train = TrainSpec(preset=train_preset, data_dir=str(data.resolve()),
                          variants=_variants(req) if req.protocol == "ablation" else ())
    folds = _folds(req, n_classes) if req.protocol == "heldout" else {}
    classes = tuple(c for m in folds.values() for c in m) if folds else _main_classes(req, n_classes)
    controllers = req.controllers or (("raw", *ablation_labels(train)) if req.protocol == "ablation"
                                      else DEFAULT_CONTROLLERS[req.protocol])
    _check_labels(req.protocol, controllers)
    return EvalConfig(
        generators=req.generators or DEFAULT_GENERATOR[req.protocol], controllers=tuple(controllers),
        classes=classes, occlusions=req.occlusions or (size.occlusions if size else (0.0,)),
        trials=req.trials if req.trials is not None else (size.trials if size else 5), seeds=req.seeds,
        protocol=req.protocol, preset=req.preset, folds=folds, train=train, objects_dir=req.objects_dir, **rest)
