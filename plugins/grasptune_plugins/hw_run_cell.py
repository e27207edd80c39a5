"""The real cell of ``grasptune run``, built generically from the plugin registry, and the proposal it executes.

Every component is ``registry.make(kind, name, options, **resources)``, the SDK's one factory. Options come
from two places: the common flags (``--robot-ip``, ``--left``, ``--hand-eye``, ...), each offered under an
option name and passed only to a component whose options dataclass has that field, and
``--<kind>-opt KEY=VALUE`` (repeatable), always passed. VALUE is read as JSON when it parses (``3``, ``true``,
``[1, 2]``, ``{"flip_rows": true}``) and as text otherwise; :mod:`grasptune_sdk.component_options` turns a text
value for a numeric option into that number and a JSON object for a dataclass-valued option into a copy of
its default with those fields replaced (e.g. a Xense ``SensorMount`` or the UR ``ServoLimits``). An unknown
key or a missing required option is an :class:`~grasptune_sdk.errors.InvalidInputError` naming the option.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from grasptune_sdk.bank import rank_by_score, select, width_screen
from grasptune_sdk.errors import GraspTuneError, InvalidInputError
from grasptune_sdk.types import GraspProposal, GripperSpec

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


def component_options(registry, kind: str, name: str, offered: dict[str, Any], explicit: dict[str, Any],
                      forced: dict[str, Any] | None = None) -> dict[str, Any]:
    """The options ``registry.make(kind, name, ...)`` gets: the offered common-flag values its options dataclass
    has a field for, every explicit ``--<kind>-opt`` (an unknown one is refused by ``make``, naming it), and the
    ``forced`` ones it has (these override explicit options: a dry run's ``activate=False``)."""
    options_cls = registry.options(kind, name)
    fields = {f.name: f for f in dataclasses.fields(options_cls)}
    flag = OPT_FLAG.get(kind, f"--{kind}-opt")
    unknown = [k for k in explicit if k not in fields]
    if unknown:
        raise InvalidInputError(flag, unknown[0], f"options of {kind} {name!r}: {', '.join(fields) or 'none'}")
    opts = {k: v for k, v in offered.items() if v is not None and k in fields}
    opts.update(explicit)
    opts.update({k: v for k, v in (forced or {}).items() if k in fields})
    for f in fields.values():
        required = f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
        if required and f.name not in opts:
            how = " or ".join(x for x in (FLAG_FOR.get(f.name), f"{flag} {f.name}=VALUE") if x)
            raise InvalidInputError(f"{kind} {name}", "nothing", f"a value for its required parameter {f.name!r} ({how})")
    return opts


def build(registry, kind: str, name: str, offered: dict[str, Any], explicit: dict[str, Any],
          forced: dict[str, Any] | None = None, **resources: Any) -> Any:
    """``registry.make`` with :func:`component_options` (the one factory; nothing else builds a component)."""
    return registry.make(kind, name, component_options(registry, kind, name, offered, explicit, forced), **resources)


def takes(registry, kind: str, name: str, option_or_resource: str) -> bool:
    """Whether ``kind`` ``name`` has this option field or resource."""
    cls = registry.get(kind, name)
    return option_or_resource in getattr(cls, "resources", ()) or \
        option_or_resource in {f.name for f in dataclasses.fields(registry.options(kind, name))}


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

    def build(self, registry, kind: str, forced: dict[str, Any] | None = None, **resources: Any) -> Any:
        return build(registry, kind, self.names[kind], self.offered.get(kind, {}), self.explicit.get(kind, {}),
                     forced, **resources)


@contextlib.contextmanager
def open_cell(registry, choice: CellChoice, *, dry_run: bool) -> Iterator[Cell]:
    """Connect gripper, arm, tactile and camera in that order; close whatever opened on the way out."""
    with contextlib.ExitStack() as stack:
        gripper = None
        if choice.names["gripper"] != NONE:
            if not takes(registry, "arm", choice.names["arm"], "gripper"):
                raise InvalidInputError("gripper", choice.names["gripper"], f"none (arm {choice.names['arm']!r} takes "
                                        "no gripper)")
            if dry_run and not takes(registry, "gripper", choice.names["gripper"], "activate"):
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


def pick(proposals: list[GraspProposal], generator: str, gripper: GripperSpec, source_file: str) -> ProposalPick:
    """The proposal bank with the real cell's screen (the width fits ``gripper``'s opening), the saved output
    ranked by the generator's own score first: the best admitted one is executed."""
    picked = select(rank_by_score(proposals), width_screen(gripper))
    return ProposalPick(picked.best, generator, picked.n, picked.n_admitted, source_file)


def load_proposal(registry, cell: Cell, *, proposal_file: Path | None, generator: str, input_file: Path | None,
                  generator_opts: dict[str, Any]) -> ProposalPick:
    """From ``--proposal FILE``, or the generator's saved output ``--input FILE`` through its adapter."""
    spec = cell.arm.gripper_spec
    if proposal_file is not None:
        p = read_proposal_json(proposal_file)
        return pick([p], generator or p.source, spec, str(proposal_file))
    if not Path(input_file).exists():
        raise InvalidInputError("input", str(input_file), f"an existing output file of generator {generator!r}")
    adapter = build(registry, "proposal", generator, {"gripper": cell.arm.gripper_spec}, generator_opts)
    pose = camera_pose_base(cell)
    if pose is None:
        print("warning: no camera, so no hand-eye pose: the generator output is taken as base frame", file=sys.stderr)
    return pick(list(adapter.from_file(str(input_file), camera_pose=pose)), generator, spec, str(input_file))
