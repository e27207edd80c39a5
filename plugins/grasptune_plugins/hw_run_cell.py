"""The real cell of ``grasptune run``, built generically from the plugin registry, and the proposal it executes.

Every component is ``registry.create(kind, name, **options)``. Options come from two places: the common
flags (``--robot-ip``, ``--left``, ``--hand-eye``, ...), each offered under a parameter name and passed only
to a class whose constructor takes that name, and ``--<kind>-opt KEY=VALUE`` (repeatable), always passed.
VALUE is read as JSON when it parses (``3``, ``true``, ``[1, 2]``, ``{"flip_rows": true}``) and as text
otherwise; a text value for a parameter whose default is a number becomes that number, and a JSON object
for a parameter whose default is a dataclass replaces those fields of the default (e.g. a Xense
``SensorMount`` or the UR ``ServoLimits``). An unknown key or a missing required parameter is an
:class:`~grasptune_sdk.errors.InvalidInputError` naming the option to pass.
"""

from __future__ import annotations

import contextlib
import dataclasses
import inspect
import json
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from grasptune_sdk.errors import GraspTuneError, InvalidInputError
from grasptune_sdk.types import GraspProposal

NONE = "none"  # --gripper none / --camera none: the cell has no such device
DEVICE_KINDS = ("arm", "gripper", "tactile", "camera")
OPT_FLAG = {"policy": "--controller-opt", "proposal": "--generator-opt"}
FLAG_FOR = {"robot_ip": "--robot-ip", "host": "--robot-ip", "left": "--left", "right": "--right",
            "baseline": "--baseline", "hand_eye": "--hand-eye", "serial": "--camera-serial",
            "checkpoint_path": "--checkpoint", "port": "--gripper-port", "calibration": "--gripper-calibration"}


def hardware_registry():
    """The registry, with the built-in hardware plugin even before its entry point is installed."""
    from grasptune_sdk.plugins import build_registry, get_plugin_manager

    from . import hardware

    pm = get_plugin_manager()
    if not pm.is_registered(hardware) and "ur5e-rtde" not in build_registry(pm).names("arm"):
        pm.register(hardware)
    return build_registry(pm)


def parse_value(text: str) -> Any:
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def parse_options(flag: str, items: list[str] | None) -> dict[str, Any]:
    """``["key=value", ...]`` from a repeatable ``--<kind>-opt`` flag to keyword arguments."""
    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key.strip().isidentifier():
            raise InvalidInputError(flag, item, "KEY=VALUE with KEY a parameter name, e.g. command_mode=movel")
        out[key.strip()] = parse_value(value)
    return out


def _parameters(cls: type) -> tuple[dict[str, inspect.Parameter], bool]:
    """Named constructor parameters, and whether it also takes ``**kwargs``."""
    if cls.__init__ is object.__init__:  # no constructor of its own: it takes nothing
        return {}, False
    params = dict(inspect.signature(cls.__init__).parameters)
    params.pop("self", None)
    var_kw = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())
    return {k: p for k, p in params.items() if p.kind not in (p.VAR_KEYWORD, p.VAR_POSITIONAL)}, var_kw


def accepts(cls: type, name: str) -> bool:
    return name in _parameters(cls)[0]


def _coerce(where: str, key: str, value: Any, param: inspect.Parameter | None) -> Any:
    default = None if param is None or param.default is inspect.Parameter.empty else param.default
    if isinstance(value, str) and isinstance(default, (int, float)) and not isinstance(default, bool):
        try:
            return type(default)(value)
        except ValueError:
            raise InvalidInputError(f"{where} {key}", value, f"a {type(default).__name__}") from None
    if isinstance(value, dict) and dataclasses.is_dataclass(default) and not isinstance(default, type):
        try:
            return dataclasses.replace(default, **value)
        except TypeError as exc:
            names = ", ".join(f.name for f in dataclasses.fields(default))
            raise InvalidInputError(f"{where} {key}", value, f"an object with fields of {names}", str(exc)) from None
    return value


def build_component(registry, kind: str, name: str, offered: dict[str, Any], explicit: dict[str, Any],
                    forced: dict[str, Any] | None = None) -> Any:
    """``registry.create(kind, name, ...)`` with the offered options it takes, every explicit one, and the
    ``forced`` ones it takes (these override explicit options: a dry run's ``activate=False``)."""
    cls = registry.get(kind, name)
    params, var_kw = _parameters(cls)
    flag = OPT_FLAG.get(kind, f"--{kind}-opt")
    unknown = [k for k in explicit if k not in params and not var_kw]
    if unknown:
        raise InvalidInputError(flag, unknown[0], f"parameters of {kind} {name!r}: {', '.join(params) or 'none'}")
    kwargs = {k: v for k, v in offered.items() if v is not None and k in params}
    kwargs.update(explicit)
    kwargs.update({k: v for k, v in (forced or {}).items() if k in params})
    kwargs = {k: _coerce(flag, k, v, params.get(k)) for k, v in kwargs.items()}
    for p in params.values():
        if p.default is inspect.Parameter.empty and p.name not in kwargs:
            how = " or ".join(x for x in (FLAG_FOR.get(p.name), f"{flag} {p.name}=VALUE") if x)
            raise InvalidInputError(f"{kind} {name}", "nothing",
                                    f"a value for its required parameter {p.name!r} ({how})")
    return registry.create(kind, name, **kwargs)


@dataclass
class Cell:
    """The connected devices. ``gripper`` and ``camera`` may be None (``--gripper none``, ``--camera none``)."""

    arm: Any
    tactile: Any
    camera: Any = None
    gripper: Any = None
    devices: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class CellChoice:
    """Component names per kind (devices and ``policy``), the common-flag options offered to each, and the
    explicit ``--*-opt`` ones."""

    names: dict[str, str]
    offered: dict[str, dict[str, Any]]
    explicit: dict[str, dict[str, Any]]

    def build(self, registry, kind: str, forced: dict[str, Any] | None = None, **more: Any) -> Any:
        return build_component(registry, kind, self.names[kind], {**self.offered.get(kind, {}), **more},
                               self.explicit.get(kind, {}), forced)


@contextlib.contextmanager
def open_cell(registry, choice: CellChoice, *, dry_run: bool) -> Iterator[Cell]:
    """Connect gripper, arm, tactile and camera in that order; close whatever opened on the way out."""
    with contextlib.ExitStack() as stack:
        gripper = None
        if choice.names["gripper"] != NONE:
            if not accepts(registry.get("arm", choice.names["arm"]), "gripper"):
                raise InvalidInputError("gripper", choice.names["gripper"], f"none (arm {choice.names['arm']!r} takes "
                                        "no gripper)")
            grip_cls = registry.get("gripper", choice.names["gripper"])
            if dry_run and not accepts(grip_cls, "activate"):
                print(f"warning: gripper {choice.names['gripper']!r} has no 'activate' option; connecting to it might "
                      "move its fingers", file=sys.stderr)
            # activating a gripper cycles its fingers: a dry run never does, whatever --gripper-opt says
            gripper = choice.build(registry, "gripper", forced={"activate": False} if dry_run else None)
            stack.callback(gripper.close)
        arm = choice.build(registry, "arm", **({"gripper": gripper} if gripper is not None else {}))
        stack.callback(arm.close)
        tactile = choice.build(registry, "tactile")
        stack.callback(tactile.close)
        camera = None
        if choice.names["camera"] != NONE:
            camera = choice.build(registry, "camera")
            stack.callback(camera.close)
        yield Cell(arm, tactile, camera, gripper, devices={k: choice.names[k] for k in DEVICE_KINDS})


@dataclass(frozen=True)
class ProposalPick:
    """The proposal to execute (None when none was admitted) and how many the generator produced / admitted."""

    proposal: GraspProposal | None
    generator: str
    n_proposals: int
    n_admitted: int
    source_file: str


def read_proposal_json(path: Path) -> GraspProposal:
    """A GraspProposal JSON: ``{"pose": 4x4 T_base_tcp (m), "width_m": ..., "score"?, "source"?}``."""
    try:
        data = json.loads(Path(path).read_text())
        return GraspProposal(np.array(data["pose"], dtype=np.float64), data["width_m"], data.get("score", 1.0),
                             data.get("source", "file"))
    except FileNotFoundError:
        raise InvalidInputError("proposal", str(path), "an existing GraspProposal JSON file") from None
    except (json.JSONDecodeError, KeyError, TypeError, ValueError, AttributeError) as exc:
        if isinstance(exc, GraspTuneError):
            raise
        raise InvalidInputError("proposal", str(path), 'JSON {"pose": 4x4 list, "width_m": metres}',
                                repr(exc)) from None


def camera_pose_base(cell: Cell) -> np.ndarray | None:
    """``T_base_camera`` from the hand-eye calibration and the current TCP pose; None without a camera."""
    if cell.camera is None or not hasattr(cell.camera, "camera_pose_base"):
        return None
    return cell.camera.camera_pose_base(cell.arm.state().tcp_pose_base)


def pick(proposals: list[GraspProposal], generator: str, max_opening_m: float, source_file: str) -> ProposalPick:
    """Admitted = fits the gripper's opening; the best admitted by the generator's own score is executed."""
    admitted = [p for p in proposals if p.width_m <= max_opening_m]
    best = max(admitted, key=lambda p: p.score) if admitted else None
    return ProposalPick(best, generator, len(proposals), len(admitted), source_file)


def load_proposal(registry, cell: Cell, *, proposal_file: Path | None, generator: str, input_file: Path | None,
                  generator_opts: dict[str, Any]) -> ProposalPick:
    """From ``--proposal FILE``, or the generator's saved output ``--input FILE`` through its adapter."""
    max_open = cell.arm.gripper_spec.max_opening_m
    if proposal_file is not None:
        p = read_proposal_json(proposal_file)
        return pick([p], generator or p.source, max_open, str(proposal_file))
    if not Path(input_file).exists():
        raise InvalidInputError("input", str(input_file), f"an existing output file of generator {generator!r}")
    adapter = build_component(registry, "proposal", generator, {"gripper": cell.arm.gripper_spec}, generator_opts)
    pose = camera_pose_base(cell)
    if pose is None:
        print("warning: no camera, so no hand-eye pose: the generator output is taken as base frame", file=sys.stderr)
    return pick(list(adapter.from_file(str(input_file), camera_pose=pose)), generator, max_open, str(input_file))
