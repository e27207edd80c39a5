"""Write four small mesh objects (never seen in training) for `grasptune eval --objects DIR`.

    python examples/make_test_meshes.py runs/meshes
    grasptune eval --generator vgn --objects runs/meshes --classes all --controllers raw,scripted,grasptune \
        --trials 3 --out runs/meshes_vgn
"""

import json
import sys
from pathlib import Path

import numpy as np
import trimesh

out = Path(sys.argv[1] if len(sys.argv) > 1 else "runs/meshes")
out.mkdir(parents=True, exist_ok=True)
egg = trimesh.creation.icosphere(subdivisions=3, radius=0.026)  # metres
egg.apply_scale([1.0, 1.0, 1.35])
egg.export(out / "egg.obj")
pill = trimesh.creation.capsule(height=0.07, radius=0.017)
pill.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))  # lying down
pill.export(out / "pill_bottle.obj")
t = np.linspace(0, 2 * np.pi, 40, endpoint=False)
rim = lambda r, z: np.c_[r * np.cos(t), r * np.sin(t), np.full_like(t, z)]  # noqa: E731
trimesh.convex.convex_hull(np.r_[rim(0.028, 0.0), rim(0.038, 0.09)]).export(out / "cup.stl")
bar, stem = trimesh.creation.box([0.10, 0.03, 0.03]), trimesh.creation.box([0.03, 0.03, 0.06])
stem.apply_translation([0, 0, 0.045])
trimesh.util.concatenate([bar, stem]).export(out / "t_handle.obj")  # one object, two shells: CoACD splits it
masses = {"egg": 0.06, "pill_bottle": 0.05, "cup": 0.12, "t_handle": 0.15}
(out / "objects.json").write_text(json.dumps({k: {"mass_kg": v} for k, v in masses.items()}, indent=2))
print(f"wrote {len(masses)} meshes to {out}")
