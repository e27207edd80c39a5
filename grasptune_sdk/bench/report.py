"""``DIR/report.md`` (and optionally a single-file ``DIR/report.html``), recomputed from the summary every time.

The report is a list of blocks (headings, paragraphs, :class:`~grasptune_sdk.bench.tables.Table` s, images)
rendered twice: as Markdown next to its PNGs, and as HTML with the PNGs embedded as base64 so the one
file can be mailed or attached.
"""

from __future__ import annotations

import base64
import html
from dataclasses import dataclass
from pathlib import Path
from typing import Union

from . import plots, tables
from .tables import Table


@dataclass(frozen=True)
class Heading:
    text: str


@dataclass(frozen=True)
class Para:
    text: str


@dataclass(frozen=True)
class Image:
    file: str
    alt: str


@dataclass(frozen=True)
class Links:
    """A titled list of (text, relative href) links, e.g. the replays of failing trials."""

    title: str
    items: tuple[tuple[str, str], ...]


Block = Union[Heading, Para, Table, Image, Links]


def _intro(summary: dict, config) -> list[Block]:
    p = summary["proposals"]
    t = summary.get("timing", {})
    run = summary.get("run", {})
    lines = [
        f"Protocol `{config.protocol}`{f' (preset `{config.preset}`)' if config.preset else ''}; generators "
        f"{', '.join(config.generators)}; controllers {', '.join(config.controllers)}; {config.trials} trial(s) per "
        f"(class, occlusion) cell; base seed(s) {', '.join(map(str, config.seeds))}; oracle noise {config.noise_mm} mm / "
        f"{config.noise_deg} deg; tactile {config.tactile_shape[0]}x{config.tactile_shape[1]}.",
        f"World `{config.world}`; proposal cameras {config.views or 'the world default'}; oracle error "
        f"{config.oracle_error or 'the world default'}; unholdable draws (2 mu F < m g) among admitted trials "
        f"{p.get('unholdable', 0)}; admitted proposals the true geometry rejects {p.get('truth_collisions', 0)}.",
        f"Trials {p['trials']}; with an admitted proposal {p['trials_with_admitted']}; proposals produced "
        f"{p['produced']}, admitted {p['admitted_total']}; errored episodes {p['errors']}.",
        "Rates are P(stable hold | proposal admitted), in %, with Wilson score 95 % intervals; differences (percentage "
        "points) keep the paper's normal-approximation interval for two independent binomial proportions (unclipped). "
        + tables.SMALL_NOTE,
    ]
    if t.get("episodes"):
        lines.append(f"Measured: {t['episodes']} episodes, mean {t['episode_wall_s_mean']:.2f} s each; summed trial "
                     f"time {t['trial_wall_s_total'] / 60:.1f} min"
                     + (f"; first to last append {t['appends_span_s'] / 60:.1f} min wall clock." if t.get("appends_span_s")
                        else "."))
    lines += list(run.get("notes", []))
    return [Heading("GraspTune evaluation report"), *[Para(x) for x in lines]]


def build_blocks(summary: dict, config, out_dir: Path) -> list[Block]:
    """Every block of the report; draws the PNGs into ``out_dir`` as a side effect."""
    ctrls = list(config.controllers)
    blocks: list[Block] = _intro(summary, config)
    optional = [tables.table_heldout(summary, ctrls), tables.table_ablation(summary, ctrls),
                tables.table_seeds(summary, ctrls), tables.table_training(summary)]
    blocks += [tables.table_main(summary, ctrls), tables.table_gains(summary), *[t for t in optional if t],
               tables.table_classes(summary, ctrls), tables.table_proposals(summary)]
    images = [(plots.plot_occlusion(out_dir, summary, ctrls), "success by occlusion per generator and controller"),
              (plots.plot_classes(out_dir, summary, ctrls), "success by class"),
              (plots.plot_heldout(out_dir, summary, ctrls), "held-out folds"),
              (plots.plot_ablation(out_dir, summary, ctrls), "ablation variants"),
              (plots.plot_seeds(out_dir, summary), "mean +- std across seeds")]
    return blocks + [Image(f, alt) for f, alt in images if f] + _replay_links(summary)


def _replay_links(summary: dict) -> list[Block]:
    """Links to the ``--record-failures`` replays (paths relative to the run directory)."""
    entries = (summary.get("run") or {}).get("replays") or []
    items = []
    for e in entries:
        note = "" if e.get("matches", True) else " (replay does NOT match the results row)"
        for kind in ("mp4", "rrd"):
            if e.get(kind):
                items.append((f"{e['key']} {e['controller']}: {e.get('reason', '')}{note} [{kind}]", e[kind]))
    return [Links("Replays of failing trials (MP4 video; .rrd opens in Rerun)", tuple(items))] if items else []


def render_markdown(blocks: list[Block]) -> str:
    out: list[str] = []
    for b in blocks:
        if isinstance(b, Heading):
            out += [f"# {b.text}", ""]
        elif isinstance(b, Para):
            out += [b.text, ""]
        elif isinstance(b, Table):
            out += [f"### {b.title}", "", "| " + " | ".join(b.head) + " |", "|" + "---|" * len(b.head)]
            out += ["| " + " | ".join(r) + " |" for r in b.rows] + [""]
        elif isinstance(b, Links):
            out += [f"### {b.title}", ""] + [f"- [{text}]({href})" for text, href in b.items] + [""]
        else:
            out += [f"![{b.alt}]({b.file})", ""]
    return "\n".join(out)


def render_html(blocks: list[Block], out_dir: Path) -> str:
    """One self-contained HTML page: PNGs inlined as base64 data URIs."""
    e = html.escape
    body: list[str] = []
    for b in blocks:
        if isinstance(b, Heading):
            body.append(f"<h1>{e(b.text)}</h1>")
        elif isinstance(b, Para):
            body.append(f"<p>{e(b.text).replace('`', '')}</p>")
        elif isinstance(b, Table):
            head = "".join(f"<th>{e(h)}</th>" for h in b.head)
            rows = "".join("<tr>" + "".join(f"<td>{e(c)}</td>" for c in r) + "</tr>" for r in b.rows)
            body.append(f"<h3>{e(b.title)}</h3><table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>")
        elif isinstance(b, Links):
            items = "".join(f'<li><a href="{e(href)}">{e(text)}</a></li>' for text, href in b.items)
            body.append(f"<h3>{e(b.title)}</h3><ul class='replays'>{items}</ul>")
        else:
            data = base64.b64encode((Path(out_dir) / b.file).read_bytes()).decode("ascii")
            body.append(f'<figure><img alt="{e(b.alt)}" src="data:image/png;base64,{data}"/>'
                        f"<figcaption>{e(b.alt)}</figcaption></figure>")
    style = ("body{font-family:sans-serif;max-width:1100px;margin:2em auto}table{border-collapse:collapse;"
             "margin-bottom:1em}td,th{border:1px solid #ccc;padding:2px 6px;font-size:13px}img{max-width:100%}")
    return (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>GraspTune evaluation report</title>"
            f"<style>{style}</style></head><body>{''.join(body)}</body></html>")


def write_report(out_dir: Path, summary: dict, config, html_report: bool = False) -> Path:
    """Write ``report.md`` (and ``report.html`` when asked) with their PNGs into ``out_dir``."""
    out_dir = Path(out_dir)
    blocks = build_blocks(summary, config, out_dir)
    path = out_dir / "report.md"
    path.write_text(render_markdown(blocks))
    if html_report:
        (out_dir / "report.html").write_text(render_html(blocks, out_dir))
    return path
