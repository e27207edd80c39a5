"""Preparing a ``--objects`` folder once, before any simulated world is built: the decomposition step.

:func:`plan` says, per mesh file, whether its convex parts are already in the cache (``"cached"``), come
from the file itself (``"file"``, a pre-decomposed OBJ, see :mod:`.meshes`) or need CoACD (``"coacd"``);
:func:`estimate_seconds` turns that into the wall time printed before a run; :func:`prepare` computes and
caches what is missing, reporting each mesh as it starts and ends. ``grasptune eval`` runs it in the
parent process, so N workers read the cache instead of each running the same decompositions (CoACD
releases the GIL, so a progress display keeps refreshing meanwhile).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from . import meshes

# Documented constants for the estimate, per mesh needing work (2-vCPU development box, one thread):
# CoACD took 5.5-11 s on the T handle of examples/make_test_meshes.py and 0.1-0.2 s on its convex meshes;
# 13 YCB scans took more than 7 min per worker (issue 14), i.e. >= 30 s each. A mesh within 1 % of its
# hull's volume is estimated as convex.
COACD_CONVEX_S = 0.5
COACD_NONCONVEX_S = 30.0
FILE_PARTS_S = 0.5


@dataclass(frozen=True)
class MeshPlan:
    """One mesh file and what preparing it takes: ``status`` is ``cached``, ``file`` or ``coacd``."""

    path: Path
    status: str
    estimate_s: float


@dataclass(frozen=True)
class MeshEvent:
    """Progress of :func:`prepare`: mesh ``index`` (0-based) of ``total`` needing work; ``seconds`` and
    ``n_parts`` are set when it is done."""

    name: str
    index: int
    total: int
    status: str
    done: bool
    seconds: float | None = None
    n_parts: int | None = None


def _convex_estimate(path: Path) -> float:
    import trimesh

    try:
        mesh = trimesh.load(str(path), force="mesh", process=True)
        convex = mesh.is_watertight and mesh.volume >= meshes.CONVEX_VOLUME_RATIO * mesh.convex_hull.volume
    except Exception:  # unreadable: prepare() raises the file-naming error
        convex = False
    return COACD_CONVEX_S if convex else COACD_NONCONVEX_S


def plan(folder: str | Path, cache_dir: str | Path | None = None) -> list[MeshPlan]:
    """What preparing every mesh of ``folder`` takes (reads each file; parses only the uncached ones)."""
    cache = Path(cache_dir) if cache_dir is not None else None
    out = []
    for path in meshes.mesh_files(Path(folder)):
        if meshes.read_cached(meshes.cache_path(path, cache)) is not None:
            out.append(MeshPlan(path, "cached", 0.0))
        elif meshes.convex_parts(path) is not None:
            out.append(MeshPlan(path, "file", FILE_PARTS_S))
        else:
            out.append(MeshPlan(path, "coacd", _convex_estimate(path)))
    return out


def estimate_seconds(items: list[MeshPlan], workers: int = 1) -> float:
    """Wall-time estimate of :func:`prepare` with ``workers`` (longest-first, so about total / workers but
    never less than the longest mesh)."""
    todo = [m.estimate_s for m in items if m.status != "cached"]
    if not todo:
        return 0.0
    if workers <= 1 or sum(m.status == "coacd" for m in items) <= 1:
        return sum(todo)
    return max(max(todo), sum(todo) / min(workers, len(todo)))


def _prepare_one(path: Path, cache: Path | None) -> tuple[str, int]:
    """Pool job: prepare and cache one mesh; (source, number of parts)."""
    prepared = meshes.prepare_mesh(path, cache)
    return prepared.source, len(prepared.parts)


def prepare(folder: str | Path, cache_dir: str | Path | None = None,
            on_event: Callable[[MeshEvent], None] | None = None,
            items: list[MeshPlan] | None = None, workers: int = 1) -> list[MeshPlan]:
    """Compute and cache the parts of every mesh that is not cached yet; returns the plan it worked from.

    With ``workers > 1`` and several meshes to decompose, up to ``workers`` fresh processes run CoACD side
    by side (CoACD is single-threaded; separate processes keep its native state apart), each writing the
    cache atomically; otherwise everything runs in this process, in file order.
    """
    cache = Path(cache_dir) if cache_dir is not None else None
    items = plan(folder, cache) if items is None else items
    todo = [m for m in items if m.status != "cached"]
    emit = on_event or (lambda ev: None)
    if workers > 1 and sum(m.status == "coacd" for m in todo) > 1:
        _prepare_in_pool(todo, cache, emit, min(workers, len(todo)))
        return items
    for i, item in enumerate(todo):
        emit(MeshEvent(item.path.name, i, len(todo), item.status, done=False))
        t0 = time.perf_counter()
        prepared = meshes.prepare_mesh(item.path, cache)
        emit(MeshEvent(item.path.name, i, len(todo), prepared.source, done=True,
                       seconds=time.perf_counter() - t0, n_parts=len(prepared.parts)))
    return items


def _prepare_in_pool(todo: list[MeshPlan], cache: Path | None, emit: Callable[[MeshEvent], None],
                     workers: int) -> None:
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    # longest first, so the slowest decomposition does not start last
    order = sorted(range(len(todo)), key=lambda i: -todo[i].estimate_s)
    with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn")) as pool:
        started: dict = {}
        for i in order:
            item = todo[i]
            started[pool.submit(_prepare_one, item.path, cache)] = (i, item, time.perf_counter())
            emit(MeshEvent(item.path.name, i, len(todo), item.status, done=False))
        pending = set(started)
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                i, item, t0 = started[fut]
                source, n_parts = fut.result()  # an InvalidInputError naming the file propagates
                emit(MeshEvent(item.path.name, i, len(todo), source, done=True,
                               seconds=time.perf_counter() - t0, n_parts=n_parts))
