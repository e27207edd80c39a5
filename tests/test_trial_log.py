"""Real-robot trial logs: durable appends, strict reading, and the same summary as a simulated run."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner

from grasptune_sdk.bench.summary import summarize
from grasptune_sdk.trial_log import TrialLog, TrialLogError, TrialRecord, read_records, summarize_logs
from grasptune_cli.from_log import collect_logs, from_log_command

# (log, controller, category, trial id, admitted, operator says held); raw and grasptune share placements
TRIALS = [
    ("a", "grasptune", "apple", "apple-1", True, True),  # grasptune first in the file: order must still be raw first
    ("a", "raw", "apple", "apple-1", True, True),
    ("a", "raw", "apple", "apple-2", True, False),
    ("a", "raw", "apple", "apple-3", True, True),
    ("a", "raw", "pear", "pear-1", True, False),
    ("a", "raw", "pear", "pear-2", True, False),
    ("b", "grasptune", "apple", "apple-2", True, True),
    ("b", "grasptune", "apple", "apple-3", True, True),
    ("b", "grasptune", "pear", "pear-1", True, True),
    ("b", "grasptune", "pear", "pear-2", True, False),
    ("b", "grasptune", "pear", "pear-3", False, False),  # nothing admitted: counts in no rate
]


def record(controller: str, category: str, trial_id: str, admitted: bool, held: bool, **kw) -> TrialRecord:
    fields = dict(note="", judge_stable_hold=True if admitted else None, n_proposals=3, n_admitted=int(admitted),
                  wall_s=20.0, finished_at=1.0e9)
    return TrialRecord(trial_id=trial_id, generator="graspnet", category=category, controller=controller, seed=0,
                       admitted=admitted, stable_hold=held, **{**fields, **kw})


@pytest.fixture
def logs(tmp_path) -> list[Path]:
    paths = {name: tmp_path / f"{name}.jsonl" for name in ("a", "b")}
    for log, *fields in TRIALS:
        TrialLog(paths[log]).append(record(*fields))
    return [paths["a"], paths["b"]]


def hand_count(rows, **where) -> tuple[int, int]:
    picked = [t for t in rows if t[4] and all(t[{"controller": 1, "category": 2}[k]] == v for k, v in where.items())]
    return len(picked), sum(t[5] for t in picked)


def test_append_is_fsynced_and_round_trips(tmp_path, monkeypatch):
    synced = []
    real_fsync = os.fsync
    monkeypatch.setattr(os, "fsync", lambda fd: (synced.append(fd), real_fsync(fd)))
    log = TrialLog(tmp_path / "sub" / "t.jsonl")
    recs = [record("raw", "apple", "x1", True, True, final_residual=[0.001, 0.0, 0.002, 0.01]),
            record("grasptune", "pear", "x2", True, False, note="slid")]
    for r in recs:
        log.append(r)
    assert len(synced) == 2 and log.records() == recs
    assert len((tmp_path / "sub" / "t.jsonl").read_text().splitlines()) == 2


def test_a_torn_last_line_is_reported_and_the_next_append_stays_whole(tmp_path):
    path = tmp_path / "t.jsonl"
    log = TrialLog(path)
    log.append(record("raw", "apple", "x1", True, True))
    with open(path, "a") as fh:
        fh.write('{"trial_id": "x2", "gen')  # a crash mid-write
    log.append(record("raw", "apple", "x3", True, False))
    with pytest.raises(TrialLogError, match=rf"{path}:2: not valid JSON"):
        list(read_records(path))
    assert json.loads(path.read_text().splitlines()[2])["trial_id"] == "x3"


@pytest.mark.parametrize("line, says", [
    ("not json", ":2: not valid JSON"),
    ("[1, 2]", ":2: expected a JSON object"),
    ('{"trial_id": "x"}', ":2: missing field 'generator'"),
    (None, ":2: field 'stable_hold' is \"yes\", expected bool"),
    (None, ":2: field 'seed' is true, expected int"),
])
def test_malformed_line_names_file_and_line(tmp_path, line, says):
    good = record("raw", "apple", "x1", True, True).to_json()
    if line is None:
        bad = dict(good, trial_id="x2")
        bad.update({"stable_hold": "yes"} if "stable_hold" in says else {"seed": True})
        line = json.dumps(bad)
    path = tmp_path / "t.jsonl"
    path.write_text(json.dumps(good) + "\n" + line + "\n\n")
    with pytest.raises(TrialLogError) as err:
        summarize_logs([str(path)])
    assert str(err.value).startswith(f"{path}{says}")


def test_missing_log_and_the_same_log_twice_are_errors(logs, tmp_path):
    with pytest.raises(TrialLogError, match="no such trial log"):
        summarize_logs([str(tmp_path / "nope.jsonl")])
    with pytest.raises(TrialLogError, match="appears twice"):
        summarize_logs([str(logs[0]), str(logs[0])])


def test_summary_of_two_logs_equals_a_hand_count(logs):
    s = summarize_logs([str(p) for p in logs])
    assert list(s["controllers"]) == ["raw", "grasptune"]
    raw = s["controllers"]["raw"]
    assert (raw["n"], raw["successes"]) == (5, 2) == hand_count(TRIALS, controller="raw")
    assert (s["controllers"]["grasptune"]["n"], s["controllers"]["grasptune"]["successes"]) == (5, 4) \
        == hand_count(TRIALS, controller="grasptune")
    for cat in ("apple", "pear"):
        for c in ("raw", "grasptune"):
            block = s["per_class"][cat]["controllers"][c]
            assert (block["n"], block["successes"]) == hand_count(TRIALS, controller=c, category=cat)
    assert s["comparisons"]["grasptune-vs-raw"]["diff"] == pytest.approx(4 / 5 - 2 / 5)
    assert s["per_generator"]["graspnet"]["controllers"]["grasptune"]["rate"] == pytest.approx(0.8)
    # placements shared by raw and grasptune are one trial each: 5 placements + the unadmitted one
    assert (s["proposals"]["trials"], s["proposals"]["trials_with_admitted"]) == (6, 5)


def _keys(doc):
    return {k: _keys(v) for k, v in doc.items()} if isinstance(doc, dict) else "leaf"


def test_summary_has_exactly_the_structure_of_a_simulated_run(logs):
    sim_rows = [{"generator": "graspnet", "category": cat, "occlusion": 0.0, "seed": i, "trial": i, "controller": c,
                 "run_seed": 0, "fold": "", "admitted": adm, "stable_hold": held, "reason": "", "n_proposals": 3,
                 "n_admitted": int(adm), "wall_s": 1.0, "trial_wall_s": 2.0, "finished_at": 1.0e9}
                for i, (_, c, cat, _, adm, held) in enumerate(TRIALS)]
    assert _keys(summarize_logs([str(p) for p in logs])) == _keys(summarize(sim_rows, ["raw", "grasptune"]))


def cli(*args: str):
    """``grasptune eval`` as it is to be wired: ``--from-log`` plus any further logs as arguments."""
    app = typer.Typer()

    @app.command()
    def eval_command(from_log: list[Path] = typer.Option(None, "--from-log"),
                     more_logs: list[Path] = typer.Argument(None, hidden=True),
                     out: Path = typer.Option(None), json_out: bool = typer.Option(False, "--json")) -> None:
        logs = collect_logs(from_log, more_logs)
        if logs is not None:
            from_log_command(logs, out, json_out)

    return CliRunner().invoke(app, list(args))


def test_eval_from_log_prints_the_tables_and_writes_the_report(logs, tmp_path):
    result = cli("--from-log", str(logs[0]), str(logs[1]), "--out", str(tmp_path / "rep"))
    assert result.exit_code == 0, result.output
    assert "grasptune-vs-raw" in result.stdout and "Per-category" in result.stdout
    assert "pear      0/2  1/2" in result.stdout
    summary = json.loads((tmp_path / "rep" / "summary.json").read_text())
    assert summary["controllers"] == summarize_logs([str(p) for p in logs])["controllers"]
    assert summary["run"]["judge_agreement"] == {"judged": 10, "agree": 6, "judge_held_operator_dropped": 4,
                                                 "judge_dropped_operator_held": 0}
    report = (tmp_path / "rep" / "report.md").read_text()
    assert "| graspnet + grasptune | 4/5 |" in report and "| pear | 0/2 | 1/2 |" in report
    assert (tmp_path / "rep" / "success_by_class.png").stat().st_size > 0


def test_eval_from_log_json_is_one_document_and_errors_are_one_line(logs, tmp_path):
    result = cli("--from-log", str(logs[0]), "--from-log", str(logs[1]), "--json")
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert doc["controllers"]["grasptune"]["successes"] == 4 and doc["run"]["logs"] == [str(p) for p in logs]
    bad = tmp_path / "bad.jsonl"
    bad.write_text(logs[0].read_text() + "{oops\n")
    result = cli("--from-log", str(bad), "--json")
    assert result.exit_code == 2 and result.stdout == ""
    assert result.stderr.strip() == f"error: {bad}:7: not valid JSON (Expecting property name enclosed in double " \
                                    "quotes at column 2)"
    assert cli(str(logs[0])).exit_code == 2  # a log without --from-log is a usage error


# the paper's per-category real-robot counts (Table "Per-category real-robot stable-grasp success", 30 trials each)
PAPER_COUNTS = {
    "apple": (24, 28), "banana": (22, 25), "baseball": (26, 28), "cracker_box": (27, 30), "foam_brick": (30, 30),
    "golf_ball": (27, 28), "lemon": (23, 27), "mustard_bottle": (9, 16), "orange": (24, 26), "pear": (19, 24),
    "peach": (26, 28), "screwdriver": (20, 26), "plum": (6, 15), "potted_meat_can": (23, 29), "racquetball": (12, 18),
    "rubiks_cube": (29, 30), "softball": (25, 30), "strawberry": (7, 13), "tennis_ball": (23, 27),
    "tomato_soup_can": (24, 28),
}


def test_the_papers_counts_give_the_papers_real_robot_table(tmp_path):
    lines = []
    for cat, (raw_k, gt_k) in PAPER_COUNTS.items():
        for controller, k in (("raw", raw_k), ("grasptune", gt_k)):
            lines += [json.dumps(record(controller, cat, f"{cat}-{i}", True, i < k).to_json()) for i in range(30)]
    path = tmp_path / "paper.jsonl"
    path.write_text("\n".join(lines) + "\n")
    s = summarize_logs([str(path)])
    raw, gt = s["controllers"]["raw"], s["controllers"]["grasptune"]
    assert (raw["successes"], raw["n"], gt["successes"], gt["n"]) == (426, 600, 506, 600)
    assert (round(raw["rate"] * 100, 1), round(gt["rate"] * 100, 1)) == (71.0, 84.3)
    gain = s["comparisons"]["grasptune-vs-raw"]
    # paper: +13.3 pp, 95 % CI +8.7 to +18.0 pp
    assert [round(gain["diff"] * 100, 1), *[round(v * 100, 1) for v in gain["ci95"]]] == [13.3, 8.7, 18.0]
    assert {c: (b["controllers"]["raw"]["successes"], b["controllers"]["grasptune"]["successes"])
            for c, b in s["per_class"].items()} == PAPER_COUNTS
