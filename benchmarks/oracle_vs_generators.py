"""How far real generators' top admitted grasps land from the oracle grasp, next to the oracle error model.

    python benchmarks/oracle_vs_generators.py [--trials 3] [--generators vgn,contact-graspnet] [--occlusion 0]

On the same realistic-world scenes (benchmark seeds), the reference is the centred oracle (true centre of mass,
no error). For each source's top admitted proposal: the lateral distance of its TCP from the reference TCP in
the reference's x-y plane, the depth difference along the approach, the yaw difference (mod 180 deg: a parallel
jaw is symmetric) and the angle between the approach axes. The oracle error model (``realistic``) is measured
the same way, so its spread can be read against the generators'. Prints quantiles; no figure here is a target.
"""

from __future__ import annotations

import argparse
import math
import os

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from grasptune_sdk.bank import select  # noqa: E402
from grasptune_sdk.bench.plan import episode_seed  # noqa: E402
from grasptune_sdk.errors import NoGraspError  # noqa: E402
from grasptune_sdk.execution import ExecutionTiming  # noqa: E402
from grasptune_sdk.geometry import invert  # noqa: E402
from grasptune_sdk.plugins import build_registry  # noqa: E402
from grasptune_sdk.sim import EpisodeSpec, SimWorld  # noqa: E402
from grasptune_sdk.sim.catalogue import CATEGORIES  # noqa: E402
from grasptune_sdk.world_config import CENTRED_ORACLE, ORACLE_ERRORS  # noqa: E402


def grasp_error(ref: np.ndarray, T: np.ndarray) -> tuple[float, float, float, float]:
    """(lateral m, |depth| m, |yaw| rad mod pi, approach angle rad) of pose T in the reference TCP frame."""
    rel = invert(ref) @ T
    lateral = float(np.hypot(rel[0, 3], rel[1, 3]))
    yaw = abs(math.atan2(rel[1, 0], rel[0, 0]))
    yaw = min(yaw, math.pi - yaw)
    tilt = float(math.acos(np.clip(rel[2, 2], -1.0, 1.0)))
    return lateral, abs(float(rel[2, 3])), yaw, tilt


def top_admitted(world, source, scene, seed):
    """The proposal the bench would execute: the proposal bank's first admitted one (None when none is)."""
    return select(source.propose_sim(world, scene, np.random.default_rng(seed)), world.screener(ExecutionTiming())).best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=3)
    ap.add_argument("--generators", default="vgn,contact-graspnet")
    ap.add_argument("--occlusion", type=float, default=0.0)
    args = ap.parse_args()
    reg = build_registry()
    sources = {name: reg.make("proposal", name) for name in args.generators.split(",") if name}
    errors: dict[str, list[tuple[float, float, float, float]]] = {n: [] for n in [*sources, "oracle-model"]}
    with SimWorld(world="realistic") as world:
        for category in CATEGORIES:
            for trial in range(args.trials):
                seed = episode_seed(0, category, args.occlusion, trial)
                scene = world.reset(EpisodeSpec(category, seed=seed, occlusion=args.occlusion))
                try:
                    ref = world.oracle_proposal(error=CENTRED_ORACLE).pose
                except NoGraspError:  # the softball fits no grasp of the 85 mm gripper: no reference
                    continue
                model = world.oracle_proposal(error=ORACLE_ERRORS["realistic"])
                errors["oracle-model"].append(grasp_error(ref, model.pose))
                for name, source in sources.items():
                    p = top_admitted(world, source, scene, seed)
                    if p is not None:
                        errors[name].append(grasp_error(ref, p.pose))
    print(f"{'source':<18}{'n':>4}  {'lateral mm p50/p75/p90':>24}  {'>3 cm':>6}  {'|depth| mm p50/p90':>19}"
          f"  {'|yaw| deg p50/p90':>18}  {'tilt deg p50/p90':>17}")
    for name, rows in errors.items():
        if not rows:
            print(f"{name:<18}{0:>4}")
            continue
        a = np.array(rows)
        lat, dep, yaw, tilt = a[:, 0] * 1e3, a[:, 1] * 1e3, np.degrees(a[:, 2]), np.degrees(a[:, 3])
        q = lambda v, *ps: "/".join(f"{np.percentile(v, p):.0f}" for p in ps)  # noqa: E731
        print(f"{name:<18}{len(a):>4}  {q(lat, 50, 75, 90):>24}  {np.mean(lat > 30) * 100:>5.0f}%  {q(dep, 50, 90):>19}"
              f"  {q(yaw, 50, 90):>18}  {q(tilt, 50, 90):>17}")


if __name__ == "__main__":
    main()
