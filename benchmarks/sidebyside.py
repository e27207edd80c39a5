"""Time the same workload on two versions of the code in one run, interleaved: "before" and "after".

Used by the benchmark scripts that report a speed-up. ``export(rev)`` writes the tree of a git revision
(``grasptune_sdk``, ``cli``, ``plugins``) to a temporary folder with ``git archive``; the repository and the
working tree are not touched. :class:`Worker` is a long-lived Python process whose imports resolve to one
tree (cwd and ``PYTHONPATH`` point at it, ahead of the editable install), so the model loads once and each
``call`` times one repetition. Calling the two workers alternately spreads the machine's load over both
sides equally, which is what makes a ratio on a shared machine meaningful.
"""

from __future__ import annotations

import atexit
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
# main just before issue 14 (Contact-GraspNet, policy latency and mesh preparation speed-ups).
DEFAULT_BASELINE = "5450e4f"
TREE_PATHS = ("grasptune_sdk", "cli", "plugins")

# The child: import ``module``, call its ``serve_setup(**kwargs)`` to get ``fn``, then answer each input
# line (JSON kwargs) with one JSON line of ``fn(**kwargs)``.
_CHILD = r"""
import importlib, json, sys
mod = importlib.import_module(sys.argv[1])
fn = mod.serve_setup(**json.loads(sys.argv[2]))
print(json.dumps({"ready": True}), flush=True)
for line in sys.stdin:
    print(json.dumps(fn(**json.loads(line))), flush=True)
"""


def export(rev: str, dest: Path | None = None) -> Path:
    """The tree of ``rev`` under ``dest`` (default: a new temporary folder, removed when this process
    exits); returns its root."""
    if dest is None:
        root = Path(tempfile.mkdtemp(prefix=f"grasptune-{rev[:10]}-"))
        atexit.register(shutil.rmtree, root, ignore_errors=True)
    else:
        root = Path(dest)
    archive = subprocess.run(["git", "-C", str(REPO), "archive", rev, *TREE_PATHS], check=True,
                             capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(root)], input=archive, check=True)
    return root


def tree_env(root: Path, extra: dict[str, str] | None = None) -> dict[str, str]:
    """Environment whose imports of grasptune_sdk / grasptune_cli / grasptune_plugins resolve under ``root``."""
    env = dict(os.environ, **(extra or {}))
    # The child runs in ``root``; the models folder default (../shared/models of the cwd) must not move.
    models = Path.cwd().parent / "shared" / "models"
    if "GRASPTUNE_MODELS" not in env and models.is_dir():
        env["GRASPTUNE_MODELS"] = str(models)
    # The benchmark's own serving code always comes from this checkout's benchmarks/ (it uses only API
    # that both versions have); everything it imports from GraspTune comes from ``root``.
    paths = [str(root / p) for p in ("", "cli", "plugins")] + [str(REPO / "benchmarks")]
    env["PYTHONPATH"] = os.pathsep.join(paths)
    return env


class Worker:
    """``module.serve_setup(**setup)`` running in a child whose code is the tree at ``root``."""

    def __init__(self, root: Path, module: str, setup: dict | None = None, env: dict[str, str] | None = None):
        self.root = Path(root)
        self.proc = subprocess.Popen([sys.executable, "-c", _CHILD, module, json.dumps(setup or {})],
                                     cwd=self.root, env=tree_env(self.root, env), stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, text=True)
        self._read()  # {"ready": true} once the setup (model loading, warm-up) is done

    def _read(self) -> dict:
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError(f"benchmark worker in {self.root} exited (code {self.proc.wait()})")
        return json.loads(line)

    def call(self, **kwargs) -> dict:
        self.proc.stdin.write(json.dumps(kwargs) + "\n")
        self.proc.stdin.flush()
        return self._read()

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.stdin.close()
            self.proc.wait(timeout=60)

    def __enter__(self) -> "Worker":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def load_average() -> str:
    """The 1/5/15-minute load average, for the record next to every timing."""
    one, five, fifteen = os.getloadavg()
    return f"{one:.2f} / {five:.2f} / {fifteen:.2f} (1/5/15 min, {os.cpu_count()} CPUs)"
