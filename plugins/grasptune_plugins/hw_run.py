"""``grasptune run``: one refined (or raw) grasp on the real cell, logged per tick and, once the operator has
confirmed the outcome, as one line of the trial log.

    grasptune run --arm ur5e-rtde --robot-ip 192.168.1.10 --gripper robotiq --tactile xense \\
        --left OG000018 --right OG000019 --generator graspnet --input gg.npy --hand-eye T_tcp_cam.npy \\
        --category apple --controller grasptune --yes

Components come from the plugin registry by name (:mod:`.hw_run_cell`); the proposal is a GraspProposal
JSON (``--proposal``) or a generator's saved output converted by its adapter with the camera's base-frame
pose from the hand-eye calibration (``--generator NAME --input FILE``). Nothing moves without ``--yes``.
``--dry-run`` connects to every device (the gripper without activating), runs a few ticks of the
Refiner's own observation path and policy against an arm stand-in that drops every motion command, and
logs them. Standard output carries exactly one JSON document (the trial record, or the dry run's
summary); progress, prompts and vendor libraries' output go to standard error. Exit status: 0 after a
logged trial or a dry run, 1 on a device fault or when no proposal was admitted, 2 on a usage error.
"""

from __future__ import annotations

import json
import statistics
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional

import typer

from grasptune_sdk.errors import GraspTuneError, InvalidInputError
from grasptune_sdk.observers import Observers
from grasptune_sdk.trial_log import TrialLog, TrialRecord, new_trial_id
from grasptune_sdk.types import GraspProposal

from . import hw_run_cell as cells
from .hw_check import _usage, stdout_to_stderr
from .hw_run_log import DryRunArm, PolicyTap, RunObserver, TickLog

CONTROLLERS = ("grasptune", "scripted", "raw")
OUTCOMES = {"held": True, "dropped": False}
RUNS_DIR = Path("runs/real")


@dataclass(frozen=True)
class RunPlan:
    """Everything ``run`` was asked for, checked before any device is touched."""

    choice: cells.CellChoice  # devices and the policy ("policy" kind, named by --controller)
    controller: str
    proposal_file: Optional[Path]
    generator: str
    input_file: Optional[Path]
    generator_opts: dict[str, Any]
    grip_force_n: float
    category: str
    trial_id: str
    outcome: Optional[bool]
    note: Optional[str]
    ticks_log: Path
    trial_log: Path
    dry_run: bool
    dry_ticks: int


def say(message: str) -> None:
    typer.echo(message, err=True)


def _pick(registry, cell: cells.Cell, plan: RunPlan) -> Optional[cells.ProposalPick]:
    if plan.proposal_file is None and plan.input_file is None:
        return None
    return cells.load_proposal(registry, cell, proposal_file=plan.proposal_file, generator=plan.generator,
                               input_file=plan.input_file, generator_opts=plan.generator_opts)


def _median_latency(records: list) -> dict[str, float]:
    keys = sorted({k for r in records for k in r.latency_s})
    return {k: statistics.median(r.latency_s[k] for r in records if k in r.latency_s) for k in keys}


def observe_dry_run(registry, plan: RunPlan) -> dict[str, Any]:
    """Connect, observe ``plan.dry_ticks`` ticks through the Refiner with motion blocked, log, disconnect."""
    from grasptune_sdk.refiner import Refiner

    with cells.open_cell(registry, plan.choice, dry_run=True) as cell:
        say(f"connected: {cell.devices}")
        picked = _pick(registry, cell, plan)
        proposal = picked.proposal if picked is not None and picked.proposal is not None else None
        if proposal is None:  # no (admitted) proposal: observe around where the TCP is now
            proposal = GraspProposal(cell.arm.state().tcp_pose_base, cell.arm.gripper_spec.max_opening_m,
                                     source="dry-run-current-pose", max_opening_m=cell.arm.gripper_spec.max_opening_m)
        tap = PolicyTap(plan.choice.build(registry, "policy"), observe_only=True)
        arm = DryRunArm(cell.arm)
        log = TickLog(plan.ticks_log)
        observer = RunObserver(log, tap, dry_run=True, context={"controller": plan.controller, "devices": cell.devices})
        observers = Observers(registry.plugin_manager)
        refiner = Refiner(arm, cell.tactile, tap, cell.camera, grip_force_n=plan.grip_force_n, observers=observers)
        try:
            with observers.attached(observer):
                refiner.begin(proposal)
                while not refiner.done and len(observer.records) < plan.dry_ticks:
                    refiner.step()
                observer.flush()
                # the Refiner calls stop() only when it aborts; then finish() returns at once with the reason
                aborted = refiner.finish().reason if "stop" in arm.blocked else None
        finally:
            observer.flush()
            log.close()
    blocked = {name: arm.blocked.count(name) for name in dict.fromkeys(arm.blocked)}
    return {"dry_run": True, "ticks": len(observer.records), "ticks_log": str(plan.ticks_log), "devices": cell.devices,
            "controller": plan.controller, "proposal": proposal.to_json(), "aborted": aborted,
            "generator": picked.generator if picked else None, "n_proposals": picked.n_proposals if picked else None,
            "n_admitted": picked.n_admitted if picked else None, "blocked_commands": blocked,
            "latency_s_median": _median_latency(observer.records)}


def ask_operator(judge: bool, reason: str, plan: RunPlan) -> tuple[bool, str, str]:
    """The operator's verdict: ``--outcome``/``--note`` when given, else asked on the terminal (stderr)."""
    if plan.outcome is not None:
        return plan.outcome, plan.note or "", "flag"
    say(f"automatic judge: {'held' if judge else 'not held'} ({reason})")
    while True:
        answer = typer.prompt("Stable hold for 3 s? [y/n]", err=True).strip().lower()
        if answer in ("y", "yes", "n", "no"):
            break
        say("answer y or n")
    note = plan.note if plan.note is not None else typer.prompt("Note", default="", show_default=False, err=True)
    return answer.startswith("y"), note, "operator"


def _record(plan: RunPlan, picked: cells.ProposalPick, devices: dict, **fields: Any) -> TrialRecord:
    return TrialRecord(trial_id=plan.trial_id, generator=picked.generator, category=plan.category,
                       controller=plan.controller, seed=plan.choice.offered["policy"]["seed"],
                       n_proposals=picked.n_proposals, n_admitted=picked.n_admitted,
                       checkpoint=plan.choice.offered["policy"]["checkpoint_path"], devices=devices,
                       ticks_log=str(plan.ticks_log), **fields)


def real_run(registry, plan: RunPlan) -> TrialRecord:
    """Execute one grasp, ask the operator while the object is still held, append the trial record."""
    from grasptune_sdk.refiner import Refiner

    with cells.open_cell(registry, plan.choice, dry_run=False) as cell:
        say(f"connected: {cell.devices}")
        picked = _pick(registry, cell, plan)
        policy = plan.choice.build(registry, "policy")
        if picked.proposal is None:
            rec = _record(plan, picked, cell.devices, admitted=False, stable_hold=False, confirmed_by="none",
                          reason=f"no admitted proposal ({picked.n_proposals} produced, none fits the "
                                 f"{cell.arm.gripper_spec.max_opening_m * 1e3:.0f} mm opening)")
            TrialLog(plan.trial_log).append(rec)
            return rec
        tap = PolicyTap(policy)
        log = TickLog(plan.ticks_log)
        observer = RunObserver(log, tap, context={"controller": plan.controller, "devices": cell.devices,
                                                  "trial_id": plan.trial_id, "category": plan.category})
        observers = Observers(registry.plugin_manager)
        refiner = Refiner(cell.arm, cell.tactile, tap, cell.camera, grip_force_n=plan.grip_force_n, observers=observers)
        started = time.time()
        try:
            with observers.attached(observer):
                outcome = refiner.execute(picked.proposal)
        finally:
            observer.flush()
            log.close()
        finished = time.time()
        say(f"{outcome.phase.value}: {outcome.reason} ({outcome.refinement_steps} refinement ticks)")
        try:
            stable, note, confirmed_by = ask_operator(outcome.stable_hold, outcome.reason, plan)
        except typer.Abort:
            raise GraspTuneError(f"no operator answer: trial {plan.trial_id} was NOT logged "
                                 f"(its ticks are in {plan.ticks_log})") from None
    rec = _record(plan, picked, cell.devices, admitted=True, stable_hold=stable, note=note, confirmed_by=confirmed_by,
                  judge_stable_hold=outcome.stable_hold, judge_reason=outcome.reason, reason=outcome.reason,
                  phase=outcome.phase.value, refinement_steps=outcome.refinement_steps,
                  final_close_trigger=outcome.final_close_trigger, post_close_ready=outcome.post_close_ready,
                  final_residual=None if outcome.final_residual is None else [float(v) for v in outcome.final_residual],
                  proposal=picked.proposal.to_json(), started_at=started, finished_at=finished,
                  wall_s=finished - started)
    TrialLog(plan.trial_log).append(rec)
    return rec


def _check_sources(dry: bool, proposal: Optional[Path], generator: str, input_file: Optional[Path]) -> None:
    if proposal is not None and input_file is not None:
        _usage("give either --proposal FILE or --generator NAME --input FILE, not both")
    if input_file is not None and not generator:
        _usage("--input FILE needs --generator NAME (the adapter that reads it)")
    if not dry and proposal is None and input_file is None:
        _usage("no proposal: pass --proposal FILE (GraspProposal JSON) or --generator NAME --input FILE")


def build_plan(opts: dict[str, Any]) -> RunPlan:
    """Check the options (usage errors exit 2) and gather them into a :class:`RunPlan`."""
    o = opts
    dry = o["dry_run"]
    _check_sources(dry, o["proposal"], o["generator"], o["input_file"])
    if not dry and not o["category"]:
        _usage("--category NAME is required: the object class this trial goes under in the per-class tables")
    if o["outcome"] and o["outcome"] not in OUTCOMES:
        _usage(f"--outcome must be held or dropped, not {o['outcome']!r}")
    if o["ticks"] < 1:
        _usage("--ticks must be >= 1")
    baseline = o["baseline"]
    if baseline is not None and not baseline.exists():
        _usage(f"--baseline {baseline} does not exist: capture one with `grasptune xense calibrate` (nothing touching)")
    explicit = {k: cells.parse_options(f"--{k}-opt", o[f"{k}_opt"]) for k in ("arm", "gripper", "tactile", "camera")}
    explicit["policy"] = cells.parse_options("--controller-opt", o["controller_opt"])
    offered = {
        "arm": {"robot_ip": o["robot_ip"] or None},
        "gripper": {"host": o["robot_ip"] or None, "port": o["gripper_port"] or None,
                    "calibration": o["gripper_calibration"] or None},
        "tactile": {"left": cells.parse_value(o["left"]) if o["left"] else None,
                    "right": cells.parse_value(o["right"]) if o["right"] else None,
                    "baseline": str(baseline) if baseline is not None else None},
        "camera": {"serial": o["camera_serial"] or None, "hand_eye": o["hand_eye"] or None},
        "policy": {"checkpoint_path": o["checkpoint"] or None, "seed": o["seed"]},
    }
    names = {"arm": o["arm"], "gripper": o["gripper"], "tactile": o["tactile"], "camera": o["camera"],
             "policy": o["controller"]}
    trial_id = o["trial_id"] or new_trial_id()
    stamp = new_trial_id() + ("-dry-run" if dry else "")
    return RunPlan(
        choice=cells.CellChoice(names, offered, explicit), controller=o["controller"],
        proposal_file=o["proposal"], generator=o["generator"], input_file=o["input_file"],
        generator_opts=cells.parse_options("--generator-opt", o["generator_opt"]), grip_force_n=o["grip_force_n"],
        category=o["category"], trial_id=trial_id, outcome=OUTCOMES.get(o["outcome"]) if o["outcome"] else None,
        note=o["note"], ticks_log=o["log"] or RUNS_DIR / stamp / "ticks.jsonl", trial_log=o["trial_log"],
        dry_run=dry, dry_ticks=o["ticks"])


def run(
    arm: str = typer.Option("ur5e-rtde", help="arm component (registry name)"),
    robot_ip: str = typer.Option("", help="robot controller address (arm robot_ip; Robotiq URCap host)"),
    gripper: str = typer.Option("robotiq", help="gripper component: robotiq, jodell, ... or none"),
    gripper_port: str = typer.Option("", help="gripper port: Jodell serial device, or the Robotiq URCap TCP port"),
    gripper_calibration: str = typer.Option("", help="gripper calibration JSON"),
    tactile: str = typer.Option("xense", help="tactile component (registry name)"),
    left: str = typer.Option("", help="left tactile sensor (Xense serial or camera index)"),
    right: str = typer.Option("", help="right tactile sensor (Xense serial or camera index)"),
    baseline: Optional[Path] = typer.Option(None, help="no-load baseline from `grasptune xense calibrate`"),
    camera: str = typer.Option("realsense", help="depth camera component, or none"),
    camera_serial: str = typer.Option("", help="camera serial (default: the only one)"),
    hand_eye: str = typer.Option("", help="hand-eye calibration .npy/.json (T_tcp_camera)"),
    generator: str = typer.Option("", help="proposal generator whose saved output --input is (graspnet, vgn, ...); "
                                  "with --proposal, only the label in the trial log"),
    input_file: Optional[Path] = typer.Option(None, "--input", help="the generator's saved output"),
    proposal: Optional[Path] = typer.Option(None, help="a GraspProposal JSON (pose: 4x4 T_base_tcp, width_m)"),
    controller: str = typer.Option("grasptune", "--controller", "--policy", help="grasptune, scripted or raw "
                                   "(any registered policy)"),
    checkpoint: str = typer.Option("", help="checkpoint for the grasptune policy (default: the shipped one)"),
    seed: int = typer.Option(0, help="policy seed (the diffusion policy's sampling)"),
    grip_force_n: float = typer.Option(10.0, help="grip force limit, newtons"),
    category: str = typer.Option("", help="object class of this trial (required for a real run)"),
    trial_id: str = typer.Option("", help="trial id (the same id for one placement run by several controllers); "
                                 "default: a new unique id"),
    outcome: str = typer.Option("", help="held or dropped: the operator's verdict, instead of asking"),
    note: Optional[str] = typer.Option(None, help="operator note for the trial log (asked for when omitted)"),
    log: Optional[Path] = typer.Option(None, help="per-tick JSONL log (default runs/real/<timestamp>/ticks.jsonl)"),
    trial_log: Path = typer.Option(RUNS_DIR / "trials.jsonl", help="trial log (JSONL) the trial is appended to"),
    dry_run: bool = typer.Option(False, "--dry-run", help="connect, observe and log a few ticks; move nothing"),
    ticks: int = typer.Option(10, help="ticks to observe in a dry run"),
    arm_opt: Optional[list[str]] = typer.Option(None, help="arm constructor option KEY=VALUE (repeatable)"),
    gripper_opt: Optional[list[str]] = typer.Option(None, help="gripper constructor option KEY=VALUE"),
    tactile_opt: Optional[list[str]] = typer.Option(None, help="tactile constructor option KEY=VALUE"),
    camera_opt: Optional[list[str]] = typer.Option(None, help="camera constructor option KEY=VALUE"),
    controller_opt: Optional[list[str]] = typer.Option(None, help="policy constructor option KEY=VALUE"),
    generator_opt: Optional[list[str]] = typer.Option(None, help="proposal adapter option KEY=VALUE"),
    yes: bool = typer.Option(False, "--yes", help="really move the robot"),
) -> None:
    """Execute one refined grasp on the real cell, ask for the verdict, append it to the trial log."""
    if not (yes or dry_run):
        _usage("this moves the robot; clear the workspace, keep the e-stop at hand and pass --yes "
               "(or --dry-run to connect and log without moving)")
    plan = build_plan(dict(locals()))
    try:
        with stdout_to_stderr():  # ur_rtde's C++ prints to fd 1: keep stdout for the one JSON document
            registry = cells.hardware_registry()
            doc = observe_dry_run(registry, plan) if plan.dry_run else real_run(registry, plan).to_json()
    except InvalidInputError as exc:
        _usage(str(exc))
    except GraspTuneError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(1)
    typer.echo(json.dumps(doc))
    if not plan.dry_run:
        say(f"trial {plan.trial_id} logged to {plan.trial_log}; ticks in {plan.ticks_log}")
        if not doc["admitted"]:
            say(f"error: {doc['reason']}")
            raise typer.Exit(1)
