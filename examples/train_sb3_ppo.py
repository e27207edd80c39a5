"""Train Stable-Baselines3 PPO on ``GraspTune/Refine-v0`` (needs ``pip install 'grasptune[gym]'``).

    python examples/train_sb3_ppo.py --steps 4096 --out runs/sb3_ppo

A few thousand steps show the wiring, not a good policy: the Stage III recipe (``grasptune train``) starts PPO
from a distilled actor. Writes ``OUT/ppo_refine.zip`` and prints the episodes' mean return and hold rate.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=4096, help="environment steps of PPO")
    ap.add_argument("--n-envs", type=int, default=2, help="parallel environments (AsyncVectorEnv-style subprocesses)")
    ap.add_argument("--classes", default="apple,lemon,banana,mustard_bottle", help="comma-separated categories")
    ap.add_argument("--tactile-res", default="100x175", help="200x350 or 100x175")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("runs/sb3_ppo"))
    args = ap.parse_args()

    import gymnasium as gym
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    rows, cols = (int(v) for v in args.tactile_res.split("x"))
    kwargs = dict(classes=tuple(args.classes.split(",")), tactile_shape=(rows, cols))

    def make():
        return gym.make("grasptune_sdk.envs:GraspTune/Refine-v0", **kwargs)

    venv = make_vec_env(make, n_envs=args.n_envs, seed=args.seed, monitor_kwargs={"info_keywords": ("outcome",)},
                        vec_env_cls=SubprocVecEnv if args.n_envs > 1 else None,
                        vec_env_kwargs={"start_method": "spawn"} if args.n_envs > 1 else None)
    model = PPO("MultiInputPolicy", venv, n_steps=512, batch_size=64, n_epochs=4, learning_rate=3e-4,
                seed=args.seed, verbose=0, device="cpu")
    t0 = time.perf_counter()
    model.learn(total_timesteps=args.steps, progress_bar=False)
    wall = time.perf_counter() - t0
    args.out.mkdir(parents=True, exist_ok=True)
    model.save(args.out / "ppo_refine.zip")
    eps = list(model.ep_info_buffer)
    held = [bool(e["outcome"]["stable_hold"]) for e in eps if isinstance(e.get("outcome"), dict)]
    mean_ret = sum(e["r"] for e in eps) / len(eps) if eps else float("nan")
    print(f"PPO {model.num_timesteps} steps in {wall:.0f} s; last {len(eps)} episodes: mean return {mean_ret:.2f}, "
          f"held {sum(held)}/{len(held)}; saved {args.out / 'ppo_refine.zip'}")
    venv.close()


if __name__ == "__main__":
    main()
