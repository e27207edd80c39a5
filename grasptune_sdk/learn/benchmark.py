"""Training-cost benchmark: per-epoch wall time of Stage I and II at a given size, extrapolated to the
paper's 68,672 records, through the real ``train_stage`` code path.

Method: an in-RAM synthetic set (``--episodes`` x ``--steps`` records); after a discarded warm-up run,
each stage is run twice with one epoch capped at ``k1`` and ``k2`` batches; ``(t2 - t1) / (k2 - k1)`` is
the per-batch cost with every fixed cost (normaliser fit, Z precompute, validation, checkpoint write)
cancelled out. The CPU time other
processes used meanwhile (``foreign_cpu``, from /proc/stat) is printed so a contended run can be told apart.

    python -m grasptune_sdk.learn.benchmark [--patch 16] [--d-model 128] [--threads 1] [--bf16]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from dataclasses import replace

import numpy as np
import torch

from .dataset import assemble, episode_records
from .encoder import EncoderConfig
from .synthetic import synthetic_episode
from .targets import TargetConfig
from .trainutil import Budget

PAPER_RECORDS = 68_672


def _cpu_counters() -> tuple[int, int, int]:
    """(busy jiffies all CPUs, total jiffies, this process's jiffies)."""
    with open("/proc/stat") as f:
        vals = [int(v) for v in f.readline().split()[1:]]
    total = sum(vals[:8])
    busy = total - vals[3] - vals[4]
    with open("/proc/self/stat") as f:
        parts = f.read().rsplit(")", 1)[1].split()
    return busy, total, int(parts[11]) + int(parts[12])


class ForeignCpu:
    """Fraction of all CPU time used by other processes between start() and stop()."""

    def start(self) -> None:
        self._a = _cpu_counters()

    def stop(self) -> float:
        b = _cpu_counters()
        d_busy, d_total, d_self = b[0] - self._a[0], b[1] - self._a[1], b[2] - self._a[2]
        return max(0.0, (d_busy - d_self) / max(d_total, 1))


def synthetic_dataset(n_classes: int, per_class: int, n_steps: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    eps = []
    for c in range(n_classes):
        for i in range(per_class):
            arrays, meta = synthetic_episode(rng, n_steps)
            eps.append((f"c{c}-{i}", f"class{c}", episode_records(arrays, meta, TargetConfig()), meta))
    return assemble(eps, {"collection": {"source": "synthetic-benchmark"}})


def time_stage(stage: int, data, out: str, k1: int, k2: int, **kw) -> tuple[float, float, float, float]:
    """(wall s per batch, process-CPU s per batch, fixed wall s, foreign CPU fraction) from two capped
    one-epoch runs. With one thread the process CPU time is what the wall time would be on an idle core."""
    from .train import train_stage

    fc, wall, cpu = ForeignCpu(), [], []
    # a discarded warm-up run: oneDNN primitive creation and allocator growth would otherwise land in k1 only
    train_stage(stage, data, out, budget=Budget(1, 1, 1, 0, max_batches=2), show_progress=False, **kw)
    fc.start()
    for k in (k1, k2):
        budget = Budget(1, 1, 1, 0, max_batches=k)
        t0, c0 = time.perf_counter(), time.process_time()
        train_stage(stage, data, out, budget=budget, show_progress=False, **kw)
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    per_batch = (wall[1] - wall[0]) / (k2 - k1)
    return per_batch, (cpu[1] - cpu[0]) / (k2 - k1), wall[0] - k1 * per_batch, fc.stop()


def _timed(fn) -> tuple[float, float]:
    t0, c0 = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - t0, time.process_time() - c0


def time_stage3(data, enc_cfg: EncoderConfig, out: str) -> dict[str, tuple[float, float]]:
    """(wall s, process CPU s) at 68,672 records / 20,000 PPO steps, each extrapolated from a subset:
    Z precompute, DDIM-10 teacher labels, one distillation epoch, PPO rollout policy steps, PPO updates."""
    from .actor import ActorCritic, distill_loss
    from .diffusion import DiffusionPolicy
    from .latency import synthetic_observation, untrained_checkpoint
    from .ppo import PPOConfig, PPOTrainer
    from .trainutil import encode_all

    from .encoder import ContactSemanticEncoder

    n, res = len(data.arrays), {}
    enc, diff, actor = ContactSemanticEncoder(enc_cfg), DiffusionPolicy(), ActorCritic()
    box: dict = {}
    w, c = _timed(lambda: box.setdefault("z", encode_all(enc, data.arrays)))
    res["Z precompute"] = (w * PAPER_RECORDS / n, c * PAPER_RECORDS / n)
    z = box["z"]
    w, c = _timed(lambda: [diff.sample(z[i:i + 1024]) for i in range(0, n, 1024)])
    res["DDIM-10 teacher labels"] = (w * PAPER_RECORDS / n, c * PAPER_RECORDS / n)
    opt, teacher = torch.optim.Adam(actor.parameters(), 3e-4), torch.rand(256, 4, 4) * 2 - 1

    def distill(k: int = 20) -> None:
        for i in range(k):
            loss = distill_loss(actor, z[i * 256 % (n - 256):][:256], teacher)
            opt.zero_grad()
            loss.backward()
            opt.step()
    w, c = _timed(distill)
    res["distillation epoch"] = (w * PAPER_RECORDS / 256 / 20, c * PAPER_RECORDS / 256 / 20)
    ckpt = untrained_checkpoint(os.path.join(out, "u.pt"), enc_cfg)
    trainer = PPOTrainer(ckpt, lambda: None, PPOConfig(target_kl=None))
    obs = synthetic_observation()

    def policy_steps(k: int = 500) -> None:
        for _ in range(k):
            with torch.no_grad():
                trainer.actor.distribution(trainer._z(obs)).sample()
    w, c = _timed(policy_steps)
    res["PPO rollout policy (20k steps, no env)"] = (w * 40, c * 40)
    buf = {"z": torch.randn(2048, enc_cfg.z_dim), "act": torch.rand(2048, 4), "logp": torch.zeros(2048),
           "val": torch.zeros(2048), "adv": torch.randn(2048), "ret": torch.randn(2048)}
    w, c = _timed(lambda: trainer._update(buf, True))
    res["PPO updates (20k steps)"] = (w * 20_000 / 2048, c * 20_000 / 2048)
    return res


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description="per-epoch Stage I / II cost, extrapolated to 68,672 records")
    ap.add_argument("--patch", type=int, default=16)
    ap.add_argument("--d-model", type=int, default=128)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--bf16", action="store_true", help="Stage I bf16 autocast")
    ap.add_argument("--episodes", type=int, default=40)
    ap.add_argument("--steps", type=int, default=170)
    ap.add_argument("--k1", type=int, default=3)
    ap.add_argument("--k2", type=int, default=15)
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    os.environ.setdefault("OMP_NUM_THREADS", str(args.threads))
    data = synthetic_dataset(2, args.episodes // 2, args.steps)
    enc = replace(EncoderConfig(), patch=args.patch, d_model=args.d_model)
    bf16 = args.bf16
    batches_per_epoch = PAPER_RECORDS / 256
    print(f"records {len(data.arrays)} (train {len(data.train_idx)}), threads {args.threads}, "
          f"encoder patch {args.patch} d {args.d_model} z {enc.z_dim}, bf16 {bf16}")
    with tempfile.TemporaryDirectory() as out:
        for stage in (1, 2):
            kw = {"encoder_config": enc, "bf16": bf16} if stage == 1 else {}
            k1, k2 = (args.k1, args.k2) if stage == 1 else (args.k1 * 3, args.k2 * 3)  # Stage II batches are cheap
            per_batch, cpu_batch, fixed, foreign = time_stage(stage, data, out, k1, k2, **kw)
            cpu_epoch = cpu_batch * batches_per_epoch
            print(f"stage {stage}: wall {per_batch * 1e3:.1f} ms/batch of 256 ({256 / per_batch:.0f} samples/s, "
                  f"epoch of {PAPER_RECORDS} {per_batch * batches_per_epoch:.0f} s); process CPU "
                  f"{cpu_batch * 1e3:.1f} ms/batch ({256 / cpu_batch:.0f} samples/s, epoch "
                  f"{cpu_epoch:.0f} s, 50 epochs {50 * cpu_epoch / 60:.1f} min); "
                  f"fixed wall {fixed:.1f} s on {len(data.arrays)} records; foreign CPU {100 * foreign:.0f} %")
        fc = ForeignCpu()
        fc.start()
        for name, (w, c) in time_stage3(data, enc, out).items():
            print(f"stage 3 {name}: wall {w:.1f} s, process CPU {c:.1f} s")
        print(f"stage 3 foreign CPU {100 * fc.stop():.0f} %")


if __name__ == "__main__":
    main()
