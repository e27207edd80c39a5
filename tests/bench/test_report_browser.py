"""report.html as a real browser shows it: headless Chromium (Debian's package) loads it and runs a check."""

import json
import re
import shutil
import subprocess

import pytest

from grasptune_sdk.bench.config import EvalConfig
from grasptune_sdk.bench.report import write_report
from grasptune_sdk.bench.summary import summarize

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="headless Chromium is not installed (Debian package "
                                "`chromium`: apt-get install -y chromium; .ci/run installs it)")
CLASSES = ("apple", "banana", "mustard_bottle", "lemon", "cracker_box", "strawberry")
CHECK = """<script>window.addEventListener('load', () => {
  const imgs = [...document.images];
  document.body.setAttribute('data-check', JSON.stringify({
    images: imgs.length, decoded: imgs.filter(i => i.complete && i.naturalWidth > 100).length,
    tables: document.querySelectorAll('table').length,
    rows: document.querySelectorAll('tbody tr').length,
    captions: [...document.querySelectorAll('figcaption')].map(c => c.textContent),
    links: [...document.querySelectorAll('ul.replays a')].map(a => a.getAttribute('href'))}));
});</script>"""


def one_level_six_classes():
    """A one-level, six-class run with n = 1-2 per cell, as a small `grasptune eval --html` gives."""
    rows = []
    for k, cat in enumerate(CLASSES):
        for c, held in (("raw", k % 2 == 0), ("scripted", True)):
            for i in range(1 + k % 2):
                rows.append({"generator": "oracle", "category": cat, "occlusion": 0.0, "seed": 100 * k + i,
                             "trial": i, "controller": c, "admitted": True, "stable_hold": held, "reason": "",
                             "n_proposals": 1, "n_admitted": 1, "fold": "", "run_seed": 0})
    return rows


def render_in_chromium(html_path, tmp_path):
    page = tmp_path / "checked.html"
    page.write_text(html_path.read_text().replace("</body>", CHECK + "</body>"))
    out = subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--virtual-time-budget=10000",
                          "--dump-dom", page.as_uri()], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    m = re.search(r"data-check=\"([^\"]*)\"", out.stdout)
    assert m, "the page's check script did not run: " + out.stdout[:500]
    return json.loads(m.group(1).replace("&quot;", '"'))


def test_report_html_renders_its_figures_and_tables_in_chromium(tmp_path):
    cfg = EvalConfig(classes=CLASSES, trials=2, controllers=("raw", "scripted"))
    rows = one_level_six_classes()
    summary = summarize(rows, list(cfg.controllers))
    summary["run"] = {"replays": [{"key": "oracle/apple/0/0", "controller": "raw", "reason": "dropped",
                                   "matches": True, "mp4": "replays/a.mp4", "rrd": "replays/a.rrd"}]}
    write_report(tmp_path, summary, cfg, html_report=True)
    check = render_in_chromium(tmp_path / "report.html", tmp_path)
    assert check["images"] == check["decoded"] == 2  # both PNGs decoded by the browser, none broken
    assert check["captions"] == ["success by occlusion per generator and controller", "success by class"]
    assert check["tables"] >= 5 and check["rows"] >= 2 + 1 + len(CLASSES)  # Table I, gains, V (a row per class)
    assert check["links"] == ["replays/a.mp4", "replays/a.rrd"]
    html = (tmp_path / "report.html").read_text()
    assert "100.0 [100.0, 100.0]" not in html and "0.0 [0.0, 0.0]" not in html  # Wilson, not degenerate
    assert "100.0 [20.7, 100.0] (n=1)\u2020" in html
