"""What defines an evaluation run: :class:`EvalConfig`, stored as ``run.json`` for ``--resume``.

Execution options (worker count, Ray address, HTML output) are deliberately *not* part of it: the same run
can be continued with more workers or on a cluster, and its results must not depend on how it was executed.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from typing import Any

from ..errors import InvalidInputError
from ..world_config import ORACLE_ERRORS, world_config

PROTOCOLS = ("main", "heldout", "ablation")
LEARNED_POLICY = "grasptune"  # the registered policy whose checkpoint the heldout/ablation protocols train
TACTILE_SHAPES = ((200, 350), (100, 175))


@dataclass(frozen=True)
class TrainSpec:
    """How the heldout / ablation protocols train their policies (``grasptune train`` budgets).

    ``data_dir`` is the one demonstration store shared by every training job (absolute path; collected
    once over all 20 classes, the jobs exclude classes themselves); ``variants`` are ablation names.
    """

    preset: str = "default"
    data_dir: str = ""
    variants: tuple[str, ...] = ()
    collect_seed: int = 0

    def to_json(self) -> dict[str, Any]:
        return {**asdict(self), "variants": list(self.variants)}

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> "TrainSpec":
        return cls(**{**d, "variants": tuple(d.get("variants", ()))})


@dataclass(frozen=True)
class EvalConfig:
    """Everything that defines an evaluation run.

    Components are built from it by :mod:`.components` (which flag becomes which component option).
    ``controllers`` are labels: a registered policy name (``raw``, ``scripted``, ``grasptune``) or, in the
    ablation protocol, ``grasptune:<variant>``. ``seeds`` are base seeds; each one is a replicate with its
    own episode seeds (and, for heldout/ablation, its own training seed). ``folds`` maps a held-out fold
    name to the classes evaluated in it (heldout only); ``classes`` is then the union.
    """

    generators: tuple[str, ...] = ("oracle",)
    controllers: tuple[str, ...] = ("raw", "scripted")
    classes: tuple[str, ...] = ()
    occlusions: tuple[float, ...] = (0.0,)
    trials: int = 5
    seeds: tuple[int, ...] = (0,)
    noise_mm: float = 0.0
    noise_deg: float = 0.0
    tactile_shape: tuple[int, int] = (200, 350)
    tactile: str = "sim-indentation"  # the simulated tactile backend (a registered 'tactile' component)
    grip_force_n: float = 10.0
    objects_dir: str | None = None
    weights: str | None = None  # generator weights: a file or a models folder (offered as option 'weights')
    checkpoint: str | None = None
    episode_timeout_s: float = 300.0  # one controller's episode; a hung one becomes an error row (0 = off)
    world: str = "realistic"  # a named simulated world (grasptune_sdk.world_config), e.g. ideal, ideal+friction
    views: int | None = None  # fused proposal cameras (None: the world's; realistic 1, ideal 6)
    oracle_error: str | None = None  # oracle error model (None: the world's; realistic | centred)
    protocol: str = "main"
    preset: str | None = None
    folds: dict[str, tuple[str, ...]] = field(default_factory=dict)
    train: TrainSpec | None = None

    def __post_init__(self) -> None:
        self._check_lists()
        self._check_ranges()
        if self.protocol not in PROTOCOLS:
            raise InvalidInputError("protocol", self.protocol, " | ".join(PROTOCOLS))
        if self.protocol != "main" and self.train is None:
            raise InvalidInputError("train", None, f"a TrainSpec for the {self.protocol} protocol")
        if self.protocol == "heldout" and not self.folds:
            raise InvalidInputError("folds", "", "at least one held-out fold, e.g. A,B,C,D")

    def _check_lists(self) -> None:
        if self.trials < 1:
            raise InvalidInputError("trials", self.trials, "an integer >= 1")
        if not self.generators or len(set(self.generators)) != len(self.generators):
            raise InvalidInputError("generator", ",".join(self.generators), "distinct comma-separated generator names")
        if not self.controllers:
            raise InvalidInputError("controllers", "", "a comma-separated list of policy names")
        if len(set(self.controllers)) != len(self.controllers):
            raise InvalidInputError("controllers", ",".join(self.controllers), "distinct names")
        if not self.seeds or len(set(self.seeds)) != len(self.seeds):
            raise InvalidInputError("seeds", ",".join(map(str, self.seeds)), "distinct integers, e.g. 0,1,2")
        if not self.classes:
            raise InvalidInputError("classes", "", "at least one category")

    def _check_ranges(self) -> None:
        for occ in self.occlusions:
            if not 0.0 <= occ < 1.0:
                raise InvalidInputError("occlusion", occ, "fractions in [0, 1), e.g. 0,0.2,0.4")
        if not self.occlusions:
            raise InvalidInputError("occlusion", "", "at least one level, e.g. 0,0.2,0.4")
        if self.noise_mm < 0 or self.noise_mm > 50:
            raise InvalidInputError("noise_mm", self.noise_mm, "[0, 50] millimetres")
        if self.noise_deg < 0 or self.noise_deg > 90:
            raise InvalidInputError("noise_deg", self.noise_deg, "[0, 90] degrees")
        if not (self.episode_timeout_s == 0 or 1.0 <= self.episode_timeout_s <= 86400.0):
            raise InvalidInputError("episode_timeout_s", self.episode_timeout_s, "0 (off) or [1, 86400] seconds")
        if tuple(self.tactile_shape) not in TACTILE_SHAPES:
            raise InvalidInputError("tactile_shape", self.tactile_shape, "(200, 350) or (100, 175)")
        world_config(self.world)  # raises InvalidInputError naming the world and the accepted names
        if self.views is not None and not 1 <= self.views <= 64:
            raise InvalidInputError("views", self.views, "1..64 proposal cameras")
        if self.oracle_error is not None and self.oracle_error not in ORACLE_ERRORS:
            raise InvalidInputError("oracle_error", self.oracle_error, " | ".join(ORACLE_ERRORS))

    @property
    def generator(self) -> str:
        """The first generator (components built from the config may read it)."""
        return self.generators[0]

    @property
    def seed(self) -> int:
        """The first base seed."""
        return self.seeds[0]

    def to_json(self) -> dict[str, Any]:
        d = asdict(self)
        for key in ("generators", "controllers", "classes", "occlusions", "seeds", "tactile_shape"):
            d[key] = list(getattr(self, key))
        d["folds"] = {k: list(v) for k, v in self.folds.items()}
        d["train"] = None if self.train is None else self.train.to_json()
        # every parameter of the world (ranges, gripper, sensors, oracle error): a record, rebuilt from ``world``
        world = world_config(self.world).with_views(self.views)
        if self.oracle_error is not None:
            world = replace(world, oracle_error=ORACLE_ERRORS[self.oracle_error])
        d["world_params"] = world.to_json()
        return d

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> "EvalConfig":
        """Inverse of :meth:`to_json`; also reads the single-generator, single-seed ``run.json`` of older runs."""
        d = dict(d)
        if "generator" in d:
            d["generators"] = [d.pop("generator")]
        if "seed" in d:
            d["seeds"] = [d.pop("seed")]
        for key in ("generators", "controllers", "classes", "occlusions", "seeds", "tactile_shape"):
            if key in d:
                d[key] = tuple(d[key])
        d["folds"] = {k: tuple(v) for k, v in (d.get("folds") or {}).items()}
        d.setdefault("world", "ideal")  # runs written before worlds existed ran in what is now the ideal world
        d.pop("world_params", None)
        d.pop("extra", None)  # runs before the one factory stored an unused 'extra' dict
        d["train"] = TrainSpec.from_json(d["train"]) if d.get("train") else None
        return cls(**d)
