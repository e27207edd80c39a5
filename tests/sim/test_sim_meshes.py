"""--objects meshes: loading (multi-part, missing .mtl), decomposition cache, pre-decomposed OBJs, tactile
contact, bad files."""

import numpy as np
import pytest
import trimesh

from grasptune_sdk.errors import InvalidInputError
from grasptune_sdk.sim import EpisodeSpec, SimWorld
from grasptune_sdk.sim import meshes as meshes_mod
from grasptune_sdk.sim.scripted import scripted_grasp


def _write_multipart_obj(path, parts, objects=False, keyword="o"):
    """Shells of ``parts`` in one OBJ: one object (``objects=False``) or one ``o``/``g`` object per part."""
    lines, offset = ["mtllib nowhere.mtl", "o shells"], 0  # the .mtl does not exist
    for i, m in enumerate(parts):
        lines += [f"{keyword} convex_{i}"] if objects else []
        lines += ["usemtl missing"]
        lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in m.vertices]
        lines += [f"f {a + 1 + offset} {b + 1 + offset} {c + 1 + offset}" for a, b, c in m.faces]
        offset += len(m.vertices)
    path.write_text("\n".join(lines) + "\n")


@pytest.fixture(scope="module")
def objects_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("objects")
    # a non-convex "elbow": two overlapping boxes in one OBJ (not watertight as a union)
    a = trimesh.creation.box(extents=(0.10, 0.04, 0.04))
    b = trimesh.creation.box(extents=(0.04, 0.04, 0.08))
    b.apply_translation((0.03, 0.0, 0.02))
    _write_multipart_obj(d / "elbow.obj", [a, b])
    (d / "objects.json").write_text('{"elbow": {"mass_kg": 0.08}}')
    return d


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("cache")  # shared: CoACD takes ~5 s on the elbow, run it once


def test_mesh_object_loads_decomposes_and_gives_tactile_contact(objects_dir, cache):
    with SimWorld(tactile_shape=(100, 175), objects_dir=objects_dir, cache_dir=cache, world="ideal") as world:
        assert world.categories == ("elbow",)
        scene = world.reset(EpisodeSpec("elbow", seed=1, mass_scale=1.0))
        assert scene.mass_kg == pytest.approx(0.08) and scene.object_source.endswith("elbow.obj")
        assert world.model.ngeom - len(world.ids.object_geoms) >= 10 and len(world.ids.object_geoms) >= 2
        result = scripted_grasp(world, world.oracle_proposal())
        left, right = result.closed_frame.left_m, result.closed_frame.right_m
        assert (left > 1e-4).sum() > 100 and (right > 1e-4).sum() > 100
        assert result.held, result.reason
    assert list(cache.glob("*.npz"))


def _boom(*_a, **_k):
    raise AssertionError("called although the cache / the file's own parts should have been used")


def test_decomposition_is_cached(objects_dir, cache, monkeypatch):
    first = meshes_mod.load_objects_dir(objects_dir, cache_dir=cache)
    assert meshes_mod.prepare_mesh(objects_dir / "elbow.obj", cache).source == "coacd"
    monkeypatch.setattr(meshes_mod, "_decompose", _boom)
    monkeypatch.setattr(meshes_mod, "load_mesh_file", _boom)  # a cache hit does not even parse the mesh
    objs = meshes_mod.load_objects_dir(objects_dir, cache_dir=cache)
    assert all(p.kind == "mesh" for p in objs["elbow"].parts)
    assert [p.vertices_m.tolist() for p in objs["elbow"].parts] == [p.vertices_m.tolist() for p in first["elbow"].parts]


def _t_parts():
    bar, stem = trimesh.creation.box(extents=(0.10, 0.03, 0.03)), trimesh.creation.box(extents=(0.03, 0.03, 0.06))
    stem.apply_translation((0.0, 0.0, 0.045))
    return [bar, stem]


@pytest.mark.parametrize("keyword", ["o", "g"])
def test_pre_decomposed_obj_is_used_as_is(tmp_path, monkeypatch, keyword):
    """A V-HACD-style OBJ (one convex object / group per part) loads without CoACD, one geom per object."""
    _write_multipart_obj(tmp_path / "tee.obj", _t_parts(), objects=True, keyword=keyword)
    monkeypatch.setattr(meshes_mod, "_decompose", _boom)
    objs = meshes_mod.load_objects_dir(tmp_path, cache_dir=tmp_path / "cache")
    parts = objs["tee"].parts
    assert len(parts) == 2 and meshes_mod.prepare_mesh(tmp_path / "tee.obj", tmp_path / "cache").source == "file"
    # re-centred on the joint bounding box (x +-0.05, z -0.015 .. 0.075 -> centre z 0.03), boxes kept exactly
    lo = np.min([p.vertices_m.min(axis=0) for p in parts], axis=0)
    hi = np.max([p.vertices_m.max(axis=0) for p in parts], axis=0)
    np.testing.assert_allclose(lo, [-0.05, -0.015, -0.045], atol=1e-9)
    np.testing.assert_allclose(hi, [0.05, 0.015, 0.045], atol=1e-9)
    volume = sum(trimesh.Trimesh(p.vertices_m, p.faces).volume for p in parts)
    assert volume == pytest.approx(0.10 * 0.03 * 0.03 + 0.03 * 0.03 * 0.06, rel=1e-9)
    assert objs["tee"].mass_kg == pytest.approx(meshes_mod.DEFAULT_DENSITY_KG_M3 * volume)


def test_obj_with_a_non_convex_object_is_decomposed_whole(tmp_path, monkeypatch):
    """One open (non-convex) object among convex ones: the whole file goes to CoACD, once."""
    bar, stem = _t_parts()
    cup = trimesh.Trimesh(stem.vertices, stem.faces[2:])  # a box with one side open: not a closed convex part
    _write_multipart_obj(tmp_path / "tee.obj", [bar, cup], objects=True)
    calls = []
    monkeypatch.setattr(meshes_mod, "_decompose", lambda v, f: calls.append(len(f)) or [(v, f)])
    assert meshes_mod.convex_parts(tmp_path / "tee.obj") is None
    meshes_mod.load_objects_dir(tmp_path, cache_dir=tmp_path / "cache")
    meshes_mod.load_objects_dir(tmp_path, cache_dir=tmp_path / "cache")
    assert len(calls) == 1 and calls[0] == len(bar.faces) + len(cup.faces)


def test_bad_mesh_files_name_the_file(tmp_path):
    (tmp_path / "broken.obj").write_text("this is not an obj file\nv 1 2\n")
    with pytest.raises(InvalidInputError, match="broken.obj"):
        meshes_mod.load_objects_dir(tmp_path, cache_dir=tmp_path / "c")
    (tmp_path / "broken.obj").unlink()
    flat = trimesh.Trimesh(np.array([[0, 0, 0], [0.05, 0, 0], [0, 0.05, 0], [0.05, 0.05, 0]]),
                           np.array([[0, 1, 2], [1, 3, 2], [0, 2, 1], [1, 2, 3]]))
    flat.export(tmp_path / "flat.stl")
    with pytest.raises(InvalidInputError, match="flat.stl.*degenerate"):
        meshes_mod.load_objects_dir(tmp_path, cache_dir=tmp_path / "c")
    (tmp_path / "flat.stl").unlink()
    big = trimesh.creation.box(extents=(60.0, 40.0, 40.0))  # millimetres by mistake
    big.export(tmp_path / "huge.stl")
    with pytest.raises(InvalidInputError, match="millimetres"):
        meshes_mod.load_objects_dir(tmp_path, cache_dir=tmp_path / "c")


def test_missing_or_empty_objects_dir(tmp_path):
    with pytest.raises(InvalidInputError, match="objects_dir"):
        SimWorld(objects_dir=tmp_path / "nope")
    with pytest.raises(InvalidInputError, match="objects_dir"):
        SimWorld(objects_dir=tmp_path)
