"""Layers point down: the core never imports the CLI or the built-in plugins (docs/architecture.md)."""

import ast
from pathlib import Path

import grasptune_sdk

FORBIDDEN = ("grasptune_cli", "grasptune_plugins")


def test_core_imports_neither_the_cli_nor_the_plugins():
    root = Path(grasptune_sdk.__file__).parent
    offenders = []
    for path in sorted(root.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            offenders += [f"{path.relative_to(root.parent)}:{node.lineno} imports {n}"
                          for n in names if n.split(".")[0] in FORBIDDEN]
    assert not offenders, "\n".join(offenders)


def test_core_neither_runs_nor_loads_the_cli_by_name():
    """No ``python -m grasptune_cli`` subprocess, no ``importlib.import_module("grasptune_plugins...")``: a string
    that is exactly a forbidden module (or one of its submodules) is an import by another name."""
    root = Path(grasptune_sdk.__file__).parent
    offenders = []
    for path in sorted(root.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) and \
                    node.value.split(".")[0] in FORBIDDEN and node.value.replace(".", "").replace("_", "").isalnum():
                offenders.append(f"{path.relative_to(root.parent)}:{node.lineno} names {node.value!r}")
    assert not offenders, "\n".join(offenders)
