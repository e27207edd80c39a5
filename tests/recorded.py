"""The MuJoCo version the row fixtures were written with: tests that compare rows bit for bit need it.

The version comes from ``constraints.txt`` (the pin CI and the Quickstart install with), so it has one home.
Under another MuJoCo the physics differs in the last bits and those rows cannot match; such a test is
skipped with the reason instead of failing for a reason that is not the code's.
"""

from pathlib import Path

import mujoco
import pytest

CONSTRAINTS = Path(__file__).resolve().parents[1] / "constraints.txt"


def pinned_mujoco() -> str:
    for line in CONSTRAINTS.read_text().splitlines():
        if line.strip().startswith("mujoco=="):
            return line.split("==", 1)[1].strip()
    raise RuntimeError(f"{CONSTRAINTS} pins no mujoco version")


requires_recorded_mujoco = pytest.mark.skipif(
    mujoco.__version__ != pinned_mujoco(),
    reason=f"rows were recorded with MuJoCo {pinned_mujoco()} (constraints.txt); this is {mujoco.__version__}: "
           f"install with pip install -c constraints.txt to compare them bit for bit")
