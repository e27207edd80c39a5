"""Two costs that identical outcomes fix, each against the faster form that would change bits.

    OMP_NUM_THREADS=1 python benchmarks/fixed_costs.py [--repeats 2000]

* One pad's tactile noise per read (issue 14, goal 1): 200 x 350 float32 standard normals from the trial's
  seeded ``numpy`` generator, as ``sim/sensor_models.TactileCorruption.apply`` draws them, beside the float64
  draw. Every sample reaches the map (clipping happens after the noise), and the generator's stream decides
  every later draw, so none can be skipped or drawn by a faster generator without changing outcomes.
* The policy step's tokenizer (issue 14, goal 4): the shipped policy's grouped patch convolution on (1, 3, 64, 64),
  as ``learn/fast_step._Tokens`` runs it, beside the same patch-times-kernel sums as one batched matmul. The
  script prints the largest difference between the two outputs: the matmul form is faster, and it is not the
  same bits, so it would change the policy's actions and every recorded row.

Prints the median time per call of each, in microseconds.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import torch
import torch.nn.functional as F


def _median_us(fn, repeats: int) -> float:
    for _ in range(min(100, repeats)):
        fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter_ns()
        fn()
        times.append((time.perf_counter_ns() - t0) / 1e3)
    return statistics.median(times)


def noise_draws(repeats: int) -> None:
    rng = np.random.default_rng(0)
    shape = (200, 350)
    f32 = _median_us(lambda: rng.standard_normal(shape, dtype=np.float32), repeats)
    f64 = _median_us(lambda: rng.standard_normal(shape), repeats)
    print(f"tactile noise, one pad {shape}: float32 draw {f32:.0f} us, float64 draw {f64:.0f} us")


def tokenizer(repeats: int) -> None:
    from grasptune_sdk.learn.policy import GraspTunePolicy
    from grasptune_sdk.observation import POLICY_GRID

    tokens = GraspTunePolicy()._step.tokens  # the shipped policy's stacked tokenizer kernels
    weight, bias, patch = tokens.weight, tokens.bias, tokens.stride[0]
    # the matmul form below is the convolution only for square, unpadded patches that tile a square grid
    if tokens.padding != (0, 0) or weight.shape[-2:] != (patch, patch) or POLICY_GRID != (POLICY_GRID[0],) * 2:
        raise SystemExit("fixed_costs.py: the policy's tokenizer is not a square unpadded patchify")
    x = torch.randn(1, 3, *POLICY_GRID, generator=torch.Generator().manual_seed(0))
    n = POLICY_GRID[0] // patch

    def conv() -> torch.Tensor:
        return F.conv2d(x, weight, bias, tokens.stride, tokens.padding, groups=3)

    def matmul() -> torch.Tensor:  # (3, T, p*p) patches times (3, d, p*p) kernels, per map
        patches = x.view(3, n, patch, n, patch).permute(0, 1, 3, 2, 4).reshape(3, n * n, patch * patch)
        out = torch.baddbmm(bias.view(3, -1, 1), weight.view(3, -1, patch * patch), patches.transpose(1, 2))
        return out.view(1, -1, n, n)

    with torch.inference_mode():
        diff = (conv() - matmul()).abs().max().item()
        c, m = _median_us(conv, repeats), _median_us(matmul, repeats)
    print(f"policy tokenizer {tuple(x.shape)} -> {tuple(conv().shape)}: grouped conv {c:.0f} us, "
          f"batched matmul {m:.0f} us; largest difference {diff:.2e} (0 would be the same bits)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=2000)
    args = ap.parse_args()
    if args.repeats < 10:
        ap.error("--repeats must be >= 10")
    torch.set_num_threads(1)
    noise_draws(args.repeats)
    tokenizer(args.repeats)


if __name__ == "__main__":
    main()
