"""``grasptune collect``: scripted demonstrations in simulation, balanced over classes, resumable.

For each class the scripted controller executes proposals from ``generators`` in turn (attempt k uses
``generators[k % len]``): ``oracle`` proposals are perturbed by a random lateral offset (up to
``noise_mm_max``) and yaw error (up to ``noise_deg_max``); any other registered generator with a simulator
hook (``vgn``, ...) gives its top admitted proposal for the scene, or, when it admits none, the attempt
falls back to a perturbed oracle proposal (recorded as ``oracle-fallback``). A trajectory is kept when it reaches
stable post-close contact (post-close readiness and a stable hold) and has at least one refinement step,
until ``per_class`` are kept. Every attempt is logged (``attempts/<class>.jsonl``) so a resumed run
neither repeats nor skips attempts; each kept episode is written atomically by the store.
Workers take whole classes, so each attempts log has exactly one writer.
"""

from __future__ import annotations

import json
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .bank import select
from .bench.plan import training_seed
from .component_options import field_names
from .errors import InvalidInputError
from .execution import ExecutionTiming


RECIPE_GENERATORS: tuple[str, ...] = ("oracle", "vgn")
"""The demonstration sources of the shipped policy's recipe (``grasptune train`` and the held-out / ablation
protocols collect with these): oracle-only demonstrations never show the grasps on a box's top edge that VGN
proposes, and a policy trained on them lost those (docs/model_card.md)."""
RECIPE_PER_CLASS = {"smoke": 2, "default": 20, "paper": 20}  # demonstrations per class, per training preset
MAX_NO_GRASP = 20  # a class is given up after this many attempts with no proposal at all ...
NO_GRASP_SHARE = 0.8  # ... when they are at least this share of its attempts


@dataclass(frozen=True)
class CollectConfig:
    """What a demonstration set is made of (stored in the store's manifest)."""

    classes: tuple[str, ...]
    per_class: int = 20
    seed: int = 0
    noise_mm_max: float = 20.0  # beyond the pad overlap (10 mm), so demos include pre-contact depth centring
    noise_deg_max: float = 10.0
    tactile_shape: tuple[int, int] = (200, 350)
    grip_force_n: float = 10.0
    objects_dir: str | None = None
    max_attempts_per_class: int = 400
    generators: tuple[str, ...] = ("oracle",)
    world: str = "realistic"  # the simulated world demonstrations are collected in (grasptune_sdk.world_config)
    tactile: str = "sim-indentation"  # the simulated tactile backend (a registered 'tactile' component)
    weights: str | None = None  # generator weights (file or models folder), offered as option 'weights'

    def __post_init__(self) -> None:
        if self.per_class < 1:
            raise InvalidInputError("per_class", self.per_class, "an integer >= 1")
        if not self.classes:
            raise InvalidInputError("classes", "", "at least one category")
        if not self.generators:
            raise InvalidInputError("generators", "", "at least one proposal generator, e.g. oracle or oracle,vgn")

    def to_json(self) -> dict:
        d = asdict(self)
        d["classes"], d["tactile_shape"] = list(self.classes), list(self.tactile_shape)
        d["generators"] = list(self.generators)
        for key, default in (("tactile", "sim-indentation"), ("weights", None)):
            if d[key] == default:  # stores collected before these options keep their manifest
                del d[key]
        return d

    @classmethod
    def from_json(cls, d: dict) -> "CollectConfig":
        return cls(**{**d, "classes": tuple(d["classes"]), "tactile_shape": tuple(d["tactile_shape"]),
                      "generators": tuple(d.get("generators", ("oracle",))),
                      "world": d.get("world", "ideal")})  # stores from before worlds: the ideal world


@dataclass(frozen=True)
class ClassReport:
    category: str
    kept: int
    attempts: int
    records: int


def _episode_arrays(steps: list) -> dict[str, np.ndarray]:
    obs = [o for o, _ in steps]
    outs = [u for _, u in steps]
    return {
        "depth": np.stack([o.depth_m for o in obs]),
        "tactile_left": np.stack([o.tactile_left_m for o in obs]),
        "tactile_right": np.stack([o.tactile_right_m for o in obs]),
        "state": np.stack([o.state for o in obs]),
        "history": np.stack([o.history for o in obs]),
        "cue": np.stack([np.asarray(u.cue, dtype=np.float32) for u in outs]),
        "action": np.stack([np.asarray(u.action, dtype=np.float32) for u in outs]),
        "area_left_px": np.array([o.features.left.area_px for o in obs], np.float32),
        "area_right_px": np.array([o.features.right.area_px for o in obs], np.float32),
        "peak_left_m": np.array([o.features.left.peak_m for o in obs], np.float32),
        "peak_right_m": np.array([o.features.right.peak_m for o in obs], np.float32),
        "soft_ready": np.array([o.closure.soft_ready for o in obs], np.float32),
        "strict_ready": np.array([o.closure.strict_ready for o in obs], np.float32),
    }


def oracle_error(seed: int, mm_max: float, deg_max: float) -> tuple[float, float]:
    """The oracle error of training scene ``seed``: (lateral mm, yaw deg), each uniform from 0 to its maximum."""
    rng = np.random.default_rng(seed + 1)
    return float(rng.uniform(0, mm_max)), float(rng.uniform(0, deg_max))


class ProposalSource:
    """Proposals for demonstrations: a registered generator's top admitted grasp, else the perturbed oracle.

    Every generator, the oracle included, is built by :meth:`~grasptune_sdk.plugins.Registry.make` and screened
    by the proposal bank (:func:`grasptune_sdk.bank.select`) with the executing Refiner's ``timing``. The oracle's
    own noise is the attempt's (``noise_mm``, ``noise_deg``), so it is built per attempt; ``options`` are the
    other generators' (e.g. ``{"vgn": {"weights": ...}}``).
    """

    def __init__(self, classes: tuple[str, ...], options: dict[str, dict] | None = None,
                 timing: ExecutionTiming | None = None, registry=None) -> None:
        self.classes = classes
        self.options = dict(options or {})
        self.timing = timing or ExecutionTiming()
        self._registry = registry
        self._generators: dict = {}

    @property
    def registry(self):
        if self._registry is None:
            from .plugins import build_registry

            self._registry = build_registry()
        return self._registry

    def _generator(self, name: str, noise_mm: float, noise_deg: float):
        noise = {k: v for k, v in (("noise_mm", noise_mm), ("noise_deg", noise_deg))
                 if k in field_names(self.registry.options("proposal", name))}
        if noise:  # a generator whose error is the attempt's own (the oracle): built for this attempt
            return self.registry.make("proposal", name, {**self.options.get(name, {}), **noise})
        if name not in self._generators:
            self._generators[name] = self.registry.make("proposal", name, self.options.get(name, {}))
        return self._generators[name]

    def propose(self, world, name: str, category: str, seed: int, noise_mm: float, noise_deg: float,
                occlusion: float = 0.0):
        """(proposal, source label) for the scene ``(category, seed)`` with the nominal ``occlusion``
        (fraction of the silhouette in proposal view 0); the world is left reset to it. When ``name`` admits
        nothing, the perturbed oracle is executed anyway, labelled ``oracle-fallback``.

        ``(None, "no-grasp")`` when the generator admits nothing and the oracle has no grasp that fits the
        gripper either (the softball is wider than the 2F-85 opens at its equator).
        """
        from .errors import NoGraspError
        from .sim import EpisodeSpec

        scene = world.reset(EpisodeSpec(category=category, seed=seed, occlusion=occlusion))
        generator = self._generator(name, noise_mm, noise_deg)
        picked = select(generator.propose_sim(world, scene, np.random.default_rng(seed)), world.screener(self.timing))
        if picked.best is not None:
            return picked.best, name
        try:
            return world.oracle_proposal(noise_mm, noise_deg, rng=np.random.default_rng(seed)), "oracle-fallback"
        except NoGraspError:
            return None, "no-grasp"


def run_demo(world, policy, category: str, seed: int, noise_mm: float, noise_deg: float, proposal=None,
             tactile=None, observers=None):
    """One scripted episode through the Refiner's stepwise API; returns (steps, outcome).

    ``proposal`` (default: the oracle perturbed by ``noise_mm`` / ``noise_deg``) is executed on a freshly
    reset scene ``(category, seed)`` with that scene's grip force, read through ``tactile`` (default: the
    world's ``sim-indentation``) and reported to ``observers`` (default: the entry points' observer hooks).
    """
    from .refiner import Refiner
    from .sim import EpisodeSpec

    scene = world.reset(EpisodeSpec(category=category, seed=seed, occlusion=0.0))
    if proposal is None:
        proposal = world.oracle_proposal(noise_mm, noise_deg, rng=np.random.default_rng(seed))
    refiner = Refiner(world.arm, tactile if tactile is not None else world.tactile, policy, world.camera,
                      grip_force_n=scene.grip_force_n, judge=world.judge_hold, observers=observers)
    steps = []
    obs = refiner.begin(proposal)
    while not refiner.done:
        out = policy.act(obs)
        steps.append((obs, out))
        obs = refiner.step(out.action, out.cue).obs
    return steps, refiner.finish()


def collect_class(config_json: dict, category: str, out_dir: str) -> ClassReport:
    """Collect one class until ``per_class`` episodes are kept (resuming from its attempts log)."""
    from .controllers import ScriptedController
    from .learn.dataset import EpisodeWriter
    from .observers import Observers
    from .plugins import build_registry
    from .sim import SimWorld

    cfg = CollectConfig.from_json(config_json)
    writer = EpisodeWriter(out_dir, cfg.to_json(), clean_stale=False)  # the parent cleaned up
    log_path = Path(out_dir) / "attempts" / f"{category}.jsonl"
    log_path.parent.mkdir(parents=True, exist_ok=True)
    tried = [json.loads(l) for l in log_path.read_text().splitlines() if l.strip()] if log_path.exists() else []
    done_ids = writer.completed_ids()
    kept = sum(1 for t in tried if t["kept"] and t["episode_id"] in done_ids)
    records = sum(t.get("n_steps", 0) for t in tried if t["kept"] and t["episode_id"] in done_ids)
    attempt = max((t["attempt"] for t in tried), default=-1) + 1
    registry = build_registry()
    policy = registry.make("policy", ScriptedController.name)
    options = {g: {"weights": cfg.weights} for g in cfg.generators
               if cfg.weights and "weights" in field_names(registry.options("proposal", g))}
    source = ProposalSource(cfg.classes, options, registry=registry)
    observers = Observers(registry.plugin_manager)
    no_grasp = sum(1 for t in tried if t.get("source") == "no-grasp")
    with SimWorld(tactile_shape=cfg.tactile_shape, objects_dir=cfg.objects_dir, grip_force_n=cfg.grip_force_n,
                  world=cfg.world) as world:
        tactile = registry.make("tactile", cfg.tactile, world=world)
        # a class the sources can rarely propose for (the softball in the 85 mm gripper) is given up early
        while (kept < cfg.per_class and attempt < cfg.max_attempts_per_class
               and not (no_grasp >= MAX_NO_GRASP and no_grasp >= NO_GRASP_SHARE * attempt)):
            seed = training_seed(cfg.seed, category, attempt, stream=0)
            noise_mm, noise_deg = oracle_error(seed, cfg.noise_mm_max, cfg.noise_deg_max)
            proposal, label = source.propose(world, cfg.generators[attempt % len(cfg.generators)], category, seed,
                                             noise_mm, noise_deg)
            if proposal is None:
                steps, reason, ok = [], "no proposal fits the gripper", False
                no_grasp += 1
            else:
                steps, outcome = run_demo(world, policy, category, seed, noise_mm, noise_deg, proposal, tactile,
                                          observers)
                ok = bool(outcome.stable_hold and outcome.post_close_ready and steps)
                reason = outcome.reason
            episode_id = f"{category}-{attempt:04d}"
            if ok:
                meta = {"post_close_ready": True, "stable_hold": True, "seed": seed, "noise_mm": noise_mm,
                        "noise_deg": noise_deg, "trigger": outcome.final_close_trigger, "source": label,
                        "world": cfg.world}
                writer.write_episode(episode_id, category, _episode_arrays(steps), meta)
                kept += 1
                records += len(steps)
            with open(log_path, "a") as fh:
                fh.write(json.dumps({"attempt": attempt, "seed": seed, "kept": ok, "episode_id": episode_id,
                                     "n_steps": len(steps), "source": label, "reason": reason}) + "\n")
                fh.flush()
                os.fsync(fh.fileno())
            attempt += 1
    return ClassReport(category, kept, attempt, records)


def collect(config: CollectConfig, out_dir: str | os.PathLike[str], workers: int = 1, on_class=None) -> list[ClassReport]:
    """Collect every class (whole classes per worker); ``on_class(report)`` after each class."""
    from .learn.dataset import EpisodeWriter

    out_dir = str(out_dir)
    EpisodeWriter(out_dir, config.to_json())  # checks the manifest and removes half-written episodes once
    reports = []
    if workers <= 1:
        for cat in config.classes:
            reports.append(collect_class(config.to_json(), cat, out_dir))
            if on_class:
                on_class(reports[-1])
        return reports
    import multiprocessing as mp

    with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn")) as pool:
        futures = [pool.submit(collect_class, config.to_json(), cat, out_dir) for cat in config.classes]
        for fut in futures:
            reports.append(fut.result())
            if on_class:
                on_class(reports[-1])
    return reports


def count_kept(out_dir: str | os.PathLike[str]) -> int:
    """Completed episodes in a store (for progress displays)."""
    ep = Path(out_dir) / "episodes"
    return len(list(ep.glob("*.h5"))) if ep.is_dir() else 0
