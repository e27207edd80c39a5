"""Training the policies the heldout and ablation protocols evaluate, with the recipe of ``grasptune train``.

One demonstration store, collected once over all 20 classes (:func:`grasptune_sdk.learn.recipe.collect_demos`),
serves every job; a held-out fold's job excludes its five classes from every stage, an ablation job trains one
variant, each under the same budget (``preset``) and its replicate's seed. Stages run one child process at a
time (``python -m grasptune_sdk.learn.recipe --stage k``: the library, never the CLI), and ``stages.json`` in the job folder
records each finished stage: a resumed run skips finished stages and never retrains a job whose
``policy.pt`` exists.
"""

from __future__ import annotations

import ctypes
import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from ..learn.recipe import StageJob, collect_demos, stage_args
from .config import EvalConfig, TrainSpec
from .plan import HELDOUT_FOLDS, job_name, train_dir

STAGES = ("1", "2", "3")
STAGES_FILE = "stages.json"


@dataclass(frozen=True)
class TrainJob:
    """One policy to train: ``name`` is ``fold_A`` or a variant; ``out_dir`` holds its ``policy.pt``."""

    name: str
    seed: int
    exclude_classes: tuple[str, ...]
    ablation: str | None
    out_dir: Path

    @property
    def policy(self) -> Path:
        return self.out_dir / "policy.pt"

    @property
    def trained(self) -> bool:
        """``policy.pt`` exists and was not cut short: its stage 3 finished, or it was put there by hand."""
        path = self.out_dir / STAGES_FILE
        return self.policy.exists() and ("3" in self.finished_stages() or not path.exists())

    def finished_stages(self) -> dict[str, dict]:
        path = self.out_dir / STAGES_FILE
        return json.loads(path.read_text()) if path.exists() else {}


def jobs(config: EvalConfig, run_dir: Path) -> list[TrainJob]:
    """Every training job of a heldout / ablation run (none for the main protocol)."""
    if config.protocol == "heldout":
        return [TrainJob(job_name(f, None), s, HELDOUT_FOLDS[f], None, train_dir(run_dir, job_name(f, None), s))
                for s in config.seeds for f in config.folds]
    if config.protocol == "ablation":
        assert config.train is not None
        return [TrainJob(v, s, (), v, train_dir(run_dir, v, s)) for s in config.seeds for v in config.train.variants]
    return []


def _die_with_parent() -> None:
    """In the child, before exec: SIGKILL it if the eval process dies (no orphaned multi-hour training)."""
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except OSError:
        pass


def _stage_process(job: StageJob) -> None:
    """Run one stage in a child process that dies with this one (no orphaned multi-hour training)."""
    cmd = [sys.executable, "-m", "grasptune_sdk.learn.recipe", *stage_args(job)]
    env = dict(os.environ, OMP_NUM_THREADS=os.environ.get("OMP_NUM_THREADS", "1"))
    proc = subprocess.run(cmd, stdout=sys.stderr, stderr=sys.stderr, env=env, preexec_fn=_die_with_parent)
    if proc.returncode != 0:
        from ..errors import GraspTuneError

        raise GraspTuneError(f"training stage {job.stage} ({' '.join(cmd[2:])}) failed with exit code {proc.returncode}")


def ensure_demos(spec: TrainSpec, tactile_shape: tuple[int, int], workers: int) -> None:
    """Collect (or finish collecting) the shared store over all 20 classes; a no-op once complete."""
    from ..collect import RECIPE_GENERATORS

    collect_demos(Path(spec.data_dir), spec.preset, spec.collect_seed, workers, tuple(tactile_shape), RECIPE_GENERATORS)


def train_job(job: TrainJob, spec: TrainSpec, tactile_shape: tuple[int, int], workers: int,
              log: Callable[[str], None]) -> None:
    """Run the job's missing stages; each finished stage is recorded in ``stages.json``."""
    job.out_dir.mkdir(parents=True, exist_ok=True)
    done = job.finished_stages()
    for stage in STAGES:
        if stage in done:
            continue
        log(f"training {job.name} seed {job.seed}: stage {stage}")
        t0 = time.time()
        _stage_process(StageJob(stage, Path(spec.data_dir), job.out_dir, spec.preset, job.seed, job.ablation,
                                tuple(job.exclude_classes), tuple(tactile_shape)))
        done[stage] = {"wall_s": time.time() - t0}
        tmp = job.out_dir / (STAGES_FILE + ".tmp")
        tmp.write_text(json.dumps(done, indent=2))
        tmp.replace(job.out_dir / STAGES_FILE)  # atomic: a kill never leaves a half-written record


def run_training(config: EvalConfig, run_dir: Path, workers: int, log: Callable[[str], None],
                 on_done: Callable[[TrainJob, float, int], None] | None = None) -> list[TrainJob]:
    """Train every job of the run that is not :attr:`TrainJob.trained` yet; returns all jobs.

    ``on_done(job, wall_s, jobs_left)`` is called after each job (the caller re-estimates from it).
    """
    all_jobs = jobs(config, run_dir)
    todo = [j for j in all_jobs if not j.trained]
    if todo:
        assert config.train is not None
        ensure_demos(config.train, config.tactile_shape, workers)
        for i, job in enumerate(todo):
            t0 = time.time()
            train_job(job, config.train, config.tactile_shape, workers, log)
            if on_done:
                on_done(job, time.time() - t0, len(todo) - i - 1)
    return all_jobs


def training_walls(all_jobs: list[TrainJob]) -> dict[str, dict]:
    """Measured wall time of each job's stages (for the report), keyed ``name/seed_s``."""
    return {f"{j.name}/seed_{j.seed}": j.finished_stages() for j in all_jobs}
