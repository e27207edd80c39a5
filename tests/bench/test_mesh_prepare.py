"""--objects in an evaluation: meshes are decomposed once, in the parent, before the workers start; the
printed estimate includes that preparation; a second run finds everything cached (the cache hit of a
second load itself: tests/sim/test_sim_meshes.py)."""

import os

import numpy as np
import pytest
import trimesh

from grasptune_sdk.bench import evaluate, pool, protocol, runner
from grasptune_sdk.bench.config import EvalConfig
from grasptune_sdk.bench.evaluate import Execution
from grasptune_sdk.bench.results import ResultsStore
from grasptune_sdk.sim import mesh_prep
from grasptune_sdk.sim import meshes as meshes_mod

COUNTER = "GRASPTUNE_TEST_COACD_COUNTER"


def _count(who):
    original = meshes_mod._decompose

    def counted(v, f):
        with open(os.environ[COUNTER], "a") as fh:
            fh.write(f"{who} {os.getpid()}\n")
        return original(v, f)

    return counted


def counting_init(config_json, run_dir):
    """Worker initializer: every CoACD call in this worker is written to the counter file."""
    meshes_mod._decompose = _count("worker")
    runner.init_worker(config_json, run_dir)


def _objects(tmp_path):
    """elbow.obj needs CoACD (two overlapping boxes in one object); tee.obj is pre-decomposed (two convex
    ``o`` objects); ball.stl is convex but still goes through CoACD (one object)."""
    d = tmp_path / "objects"
    d.mkdir()
    a = trimesh.creation.box(extents=(0.10, 0.04, 0.04))
    b = trimesh.creation.box(extents=(0.04, 0.04, 0.08))
    b.apply_translation((0.03, 0.0, 0.02))
    trimesh.util.concatenate([a, b]).export(d / "elbow.obj")
    lines, offset = [], 0
    for i, m in enumerate([trimesh.creation.box(extents=(0.10, 0.03, 0.03)),
                           trimesh.creation.box(extents=(0.03, 0.03, 0.06), transform=_up(0.045))]):
        lines += [f"o convex_{i}"] + [f"v {x} {y} {z}" for x, y, z in m.vertices]
        lines += [f"f {p + 1 + offset} {q + 1 + offset} {r + 1 + offset}" for p, q, r in m.faces]
        offset += len(m.vertices)
    (d / "tee.obj").write_text("\n".join(lines) + "\n")
    return d


def _up(z):
    t = trimesh.transformations.translation_matrix((0.0, 0.0, z))
    return t


def test_decomposition_runs_once_in_the_parent_for_two_workers(tmp_path, monkeypatch):
    objects = _objects(tmp_path)
    monkeypatch.setenv("GRASPTUNE_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv(COUNTER, str(tmp_path / "coacd_calls.txt"))
    monkeypatch.setattr(meshes_mod, "_decompose", _count("parent"))
    config = EvalConfig(generators=("oracle",), controllers=("raw",), classes=("elbow", "tee"), trials=1,
                        objects_dir=str(objects), tactile_shape=(100, 175))
    assert [m.status for m in mesh_prep.plan(objects)] == ["coacd", "file"]
    store = ResultsStore(tmp_path / "out")
    store.open_run(config.to_json(), resume=False)
    logs, events = [], []
    fns = pool.WorkerFns(init=counting_init)
    monkeypatch.setattr(evaluate, "run", lambda *a, **k: _run_with(fns, *a, **k))
    protocol.evaluate_pending(config, store, Execution(workers=2), logs.append, on_mesh=events.append)

    calls = (tmp_path / "coacd_calls.txt").read_text().splitlines()
    assert len(calls) == 1 and calls[0].startswith("parent "), calls  # once, and none in the two workers
    rows = list(store.rows())
    assert len(rows) == 2 and not any(r.get("error") for r in rows), rows
    assert {r["category"] for r in rows} == {"elbow", "tee"}
    assert "preparing 2 of 2 meshes" in logs[0], logs
    started = [e.name for e in events if not e.done]
    finished = [(e.name, e.status, e.n_parts) for e in events if e.done]
    assert started == ["elbow.obj", "tee.obj"]
    assert finished[0][:2] == ("elbow.obj", "coacd") and finished[1] == ("tee.obj", "file", 2)
    assert all(e.total == 2 and e.seconds > 0 for e in events if e.done)

    # a second run of the same folder has nothing to prepare (and its workers read the same cache)
    assert [m.status for m in mesh_prep.plan(objects)] == ["cached", "cached"]


_REAL_RUN = evaluate.run


def _run_with(fns, *args, **kwargs):
    return _REAL_RUN(*args, fns=fns, **kwargs)


def test_estimate_counts_preparation(tmp_path):
    objects = _objects(tmp_path)
    trimesh.creation.icosphere(subdivisions=2, radius=0.025).export(objects / "ball.stl")
    items = mesh_prep.plan(objects, tmp_path / "cache")
    by_name = {m.path.name: m for m in items}
    assert by_name["ball.stl"].estimate_s == mesh_prep.COACD_CONVEX_S  # a convex mesh: CoACD is quick
    assert by_name["elbow.obj"].estimate_s == mesh_prep.COACD_NONCONVEX_S
    assert by_name["tee.obj"].status == "file" and by_name["tee.obj"].estimate_s == mesh_prep.FILE_PARTS_S
    total = mesh_prep.COACD_CONVEX_S + mesh_prep.COACD_NONCONVEX_S + mesh_prep.FILE_PARTS_S
    assert mesh_prep.estimate_seconds(items) == total
    assert mesh_prep.estimate_seconds(items, workers=2) == mesh_prep.COACD_NONCONVEX_S  # the longest mesh


@pytest.mark.slow  # about 30 s: four CoACD runs (two meshes, two ways) plus a process pool
def test_parallel_preparation_caches_what_sequential_preparation_does(tmp_path):
    objects = _objects(tmp_path)
    trimesh.creation.icosphere(subdivisions=2, radius=0.025).export(objects / "ball.stl")
    events = []
    mesh_prep.prepare(objects, tmp_path / "par", on_event=events.append, workers=2)  # two CoACD meshes: a pool
    mesh_prep.prepare(objects, tmp_path / "seq", workers=1)
    assert sorted(e.name for e in events if e.done) == ["ball.stl", "elbow.obj", "tee.obj"]
    for path in meshes_mod.mesh_files(objects):
        par = meshes_mod.read_cached(meshes_mod.cache_path(path, tmp_path / "par"))
        seq = meshes_mod.read_cached(meshes_mod.cache_path(path, tmp_path / "seq"))
        assert par.source == seq.source and len(par.parts) == len(seq.parts)
        for (pv, pf), (sv, sf) in zip(par.parts, seq.parts):
            np.testing.assert_array_equal(pv, sv)
            np.testing.assert_array_equal(pf, sf)
