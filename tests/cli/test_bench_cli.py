"""`grasptune bench latency`: one JSON line with the pacing it ran at, and a bad period refused by name."""

import json
import os
import subprocess
import sys

CMD = [sys.executable, "-m", "grasptune_cli", "bench", "latency"]


def run(args):
    return subprocess.run(CMD + args, capture_output=True, text=True, timeout=300,
                          env=dict(os.environ, OMP_NUM_THREADS="1"))


def test_paced_latency_prints_one_json_line():
    res = run(["--json", "-n", "100", "--warmup", "5", "--period-ms", "2"])
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert out["n"] == 100 and out["period_ms"] == 2.0 and 0 < out["p50_ms"] <= out["p99_ms"]


def test_a_period_out_of_range_is_refused_before_loading_the_policy():
    # a checkpoint that does not exist: had the policy been loaded first, the error would name it instead
    res = run(["--period-ms", "-1", "--checkpoint", "/nonexistent/policy.pt"])
    assert res.returncode == 2
    assert "--period-ms" in res.stderr and "[0, 1000] milliseconds" in res.stderr and "Traceback" not in res.stderr
