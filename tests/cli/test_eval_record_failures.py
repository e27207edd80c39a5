"""`grasptune eval --record-failures N` keeps the first N failing episodes' replays and report.html links them."""

import json
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import pytest  # noqa: E402
from typer.testing import CliRunner  # noqa: E402

from grasptune_cli.main import app  # noqa: E402


def test_record_failures_keeps_replays_next_to_the_report(tmp_path):
    pytest.importorskip("imageio_ffmpeg")
    pytest.importorskip("rerun")
    out = tmp_path / "run"
    # 40 mm / 20 deg oracle error: the raw controller drops this strawberry (seeded: every run does)
    res = CliRunner().invoke(app, ["eval", "--classes", "strawberry", "--trials", "1", "--controllers", "raw",
                                   "--noise-mm", "40", "--noise-deg", "20", "--tactile-res", "100x175", "--workers",
                                   "0", "--html", "--record-failures", "1", "--out", str(out)])
    assert res.exit_code == 0, res.output
    index = json.loads((out / "replays" / "index.json").read_text())
    assert [(e["key"], e["controller"], e["matches"]) for e in index] == [("oracle/strawberry/0/0", "raw", True)]
    assert (out / index[0]["mp4"]).stat().st_size > 0 and (out / index[0]["rrd"]).stat().st_size > 0
    html, md = (out / "report.html").read_text(), (out / "report.md").read_text()
    assert f'href="{index[0]["mp4"]}"' in html and f"]({index[0]['rrd']})" in md


def test_record_failures_rejects_a_negative_count_before_running(tmp_path):
    res = CliRunner().invoke(app, ["eval", "--classes", "apple", "--record-failures", "-1", "--out", str(tmp_path)])
    assert res.exit_code != 0 and "record-failures" in res.output and not (tmp_path / "results.jsonl").exists()
