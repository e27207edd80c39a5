"""``grasptune bench``: in-process measurements that print figures (latency of one policy step)."""

from __future__ import annotations

import os
from typing import Optional

import typer

from .output import emit_json, json_stdout, user_errors

bench_app = typer.Typer(help="Measure: policy-step latency.", no_args_is_help=True)


@bench_app.command("latency")
def latency(
    checkpoint: Optional[str] = typer.Option(None, help="Policy checkpoint (default: the shipped policy)."),
    n: int = typer.Option(1000, "-n", help="Timed policy steps after the warm-up (>= 100)."),
    warmup: int = typer.Option(100, help="Untimed steps first."),
    jit: bool = typer.Option(False, help="Use the TorchScript path."),
    period_ms: float = typer.Option(0.0, help="Start one step per period and sleep in between, as the arm's loop "
                                    "does (100 = the UR5e loop's 10 Hz); 0 times the steps back to back."),
    json_out: bool = typer.Option(False, "--json", help='One line: {"p50_ms", "p99_ms", "n", "period_ms", "load_avg_1m"}.'),
) -> None:
    """One policy step (encoder + actor, one sample, CPU, one thread) through GraspTunePolicy.act."""
    with user_errors(), json_stdout(json_out):
        from grasptune_sdk.errors import InvalidInputError
        from grasptune_sdk.learn.latency import measure_latency
        from grasptune_sdk.learn.policy import GraspTunePolicy

        if not (0.0 <= period_ms <= 1000.0):
            raise InvalidInputError("--period-ms", period_ms, "[0, 1000] milliseconds (0: back to back)")
        policy = GraspTunePolicy(checkpoint, num_threads=1, jit=jit)
        res = measure_latency(policy, n=n, warmup=warmup, period_s=period_ms / 1e3)
    load_1m = os.getloadavg()[0]  # the p99 depends on the machine's load more than on anything else
    if json_out:
        emit_json({"p50_ms": res.p50_ms, "p99_ms": res.p99_ms, "n": res.n, "period_ms": period_ms,
                   "load_avg_1m": round(load_1m, 2)})
    else:
        paced = f", one per {period_ms:g} ms" if period_ms else ", back to back"
        typer.echo(f"policy step over {res.n} calls{paced}, {res.threads} thread: p50 {res.p50_ms:.2f} ms, "
                   f"p99 {res.p99_ms:.2f} ms, max {res.max_ms:.2f} ms (load average {load_1m:.2f}, "
                   f"{os.cpu_count()} CPUs)")
