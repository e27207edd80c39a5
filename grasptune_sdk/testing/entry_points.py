"""Install a plugin for discovery without pip: a ``*.dist-info`` folder with its ``grasptune`` entry point.

``fake_distribution(root, "my-plugin", {"mine": "my_plugin.module"})`` writes
``root/my_plugin-0.1.0.dist-info/{METADATA,entry_points.txt}``; with ``root`` (and the folder holding the
module) on ``sys.path`` or ``PYTHONPATH``, :func:`grasptune_sdk.plugins.get_plugin_manager` loads it exactly as
it loads an installed distribution, in this process and in worker processes alike.
"""

from __future__ import annotations

from pathlib import Path


def fake_distribution(root: str | Path, name: str, entry_points: dict[str, str], version: str = "0.1.0",
                      group: str = "grasptune") -> Path:
    """Write the dist-info folder of distribution ``name`` with ``entry_points`` in ``group``; returns ``root``."""
    root = Path(root)
    info = root / f"{name.replace('-', '_')}-{version}.dist-info"
    info.mkdir(parents=True, exist_ok=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: {version}\n")
    lines = [f"[{group}]"] + [f"{k} = {v}" for k, v in entry_points.items()]
    (info / "entry_points.txt").write_text("\n".join(lines) + "\n")
    return root
