"""examples/train_sb3_ppo.py trains Stable-Baselines3 PPO on GraspTune/Refine-v0 end to end (slow)."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_sb3_ppo_example_runs_end_to_end(tmp_path):
    pytest.importorskip("stable_baselines3")
    out = subprocess.run([sys.executable, str(ROOT / "examples" / "train_sb3_ppo.py"), "--steps", "1024",
                          "--n-envs", "2", "--out", str(tmp_path)], capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    m = re.search(r"PPO (\d+) steps .* held (\d+)/(\d+)", out.stdout)
    assert m and int(m.group(1)) >= 1024 and int(m.group(3)) > 0, out.stdout
    assert (tmp_path / "ppo_refine.zip").stat().st_size > 0
