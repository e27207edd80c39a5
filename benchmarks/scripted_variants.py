"""Scripted-controller variants replayed on the admitted trials of a recorded ``grasptune eval`` run.

Each variant overrides ScriptedConfig fields (and ClosureConfig fields under "closure"); every variant runs on the
same admitted proposals and seeds as the run's raw rows, two processes, 200 x 350 tactile. Prints holds, and how
many raw failures each variant fixes and raw successes it breaks:

    python benchmarks/scripted_variants.py runs/f3_oracle25/results.jsonl \
        '{"base": {}, "no-depth": {"depth_max": 0.0}, "no-tactile": {"relieve_unilateral": 0, "relieve_strong": 0,
          "balance_gain": 0, "centre_gain": 0, "yaw_gain": 0}}'
"""
import json, sys, collections, multiprocessing as mp, dataclasses
import numpy as np
RES = sys.argv[1]
VARIANTS = json.loads(sys.argv[2])  # {"name": {cfg overrides}}
def work(args):
    name, over, r = args
    global W
    from grasptune_sdk.sim import EpisodeSpec
    from grasptune_sdk.refiner import Refiner
    from grasptune_sdk.controllers.scripted import ScriptedController, ScriptedConfig
    from grasptune_sdk.types import GraspProposal
    if 'W' not in globals():
        from grasptune_sdk.sim import SimWorld
        W = SimWorld(tactile_shape=(200, 350))
    W.reset(EpisodeSpec(category=r['category'], seed=r['seed'], occlusion=r['occlusion']))
    from grasptune_sdk.closure import ClosureConfig
    over = dict(over); cl = over.pop('closure', {})
    ctl = ScriptedController(dataclasses.replace(ScriptedConfig(), **over))
    out = Refiner(W.arm, W.tactile, ctl, W.camera, judge=W.judge_hold,
                  closure=dataclasses.replace(ClosureConfig(), **cl)).execute(GraspProposal(**r['proposal']))
    return name, r['category'], r['seed'], out.stable_hold
if __name__ == '__main__':
    rows = [json.loads(l) for l in open(RES)]
    raw = {(r['category'], r['seed']): r for r in rows if r['controller'] == 'raw' and r['admitted']}
    jobs = [(n, o, r) for n, o in VARIANTS.items() for r in raw.values()]
    res = collections.defaultdict(dict)
    with mp.get_context('spawn').Pool(2) as pool:
        for n, c, s, h in pool.imap_unordered(work, jobs, chunksize=4):
            res[n][(c, s)] = h
    nraw = sum(r['stable_hold'] for r in raw.values())
    print(f"raw {nraw}/{len(raw)}")
    for n in VARIANTS:
        held = res[n]; k = sum(held.values())
        gain = sum(1 for key, h in held.items() if h and not raw[key]['stable_hold'])
        loss = sum(1 for key, h in held.items() if not h and raw[key]['stable_hold'])
        lost = sorted(key[0] for key, h in held.items() if not h and raw[key]['stable_hold'])
        print(f"{n:14s} {k}/{len(held)}  fixes {gain} breaks {loss}  broken: {lost}")
