"""The report as one self-contained HTML page: the tables and every figure.

``orderbench report --format html`` writes ``report.html``: the summary, the figures of
``orderbench plot`` (performance profiles, gap and runtime vs n) and one verified solution
per problem, then the detailed tables.  Each figure is an SVG embedded as a ``data:`` URI
(vector, and each in its own document, so the figures' internal ids cannot clash), the
style sheet is inline, and nothing is loaded from anywhere else: the file can be opened
offline, mailed, or attached to a paper's supplement as it is.
"""

from __future__ import annotations

import base64
import html
import io
import logging
import os
from collections.abc import Mapping
from pathlib import Path

import pandas as pd
from matplotlib.figure import Figure

from orderbench.errors import OrderbenchError
from orderbench.instance_io import atomic_write_text, read_instance
from orderbench.plots.benchmark_figures import benchmark_figures
from orderbench.plots.solution import solution_figure
from orderbench.report.load import parse_json_column
from orderbench.report.report import Report, run_lines, sections
from orderbench.solution import Status

log = logging.getLogger(__name__)

#: A solution picture stays readable up to this many agents.
PICTURE_MAX_N = 12

_STYLE = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 75em; color: #222; }
h1 { font-size: 1.6em; } h2 { font-size: 1.25em; margin-top: 1.8em; }
table { border-collapse: collapse; font-size: 0.85em; margin: 0.5em 0 1em; }
th, td { padding: 0.2em 0.6em; border-bottom: 1px solid #ddd; text-align: left; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
th { background: #f3f3f3; }
figure { display: inline-block; margin: 0.5em; vertical-align: top; }
figure img { max-width: 100%; } .wide img { width: 60em; }
figcaption { font-size: 0.85em; color: #555; }
p.note { color: #555; }
"""


def figure_data_uri(fig: Figure) -> str:
    """A figure as an SVG ``data:`` URI."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="svg")
    return "data:image/svg+xml;base64," + base64.b64encode(buffer.getvalue()).decode("ascii")


def _table_html(table: pd.DataFrame) -> str:
    if table.empty:
        return "<p class='note'>(none)</p>"
    from orderbench.report.formatting import format_cell, right_aligned

    right = [right_aligned(table[c]) for c in table.columns]
    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in table.columns)
    body = []
    for row in table.itertuples(index=False):
        cells = "".join(f"<td class='num'>{html.escape(format_cell(v))}</td>" if r
                        else f"<td>{html.escape(format_cell(v))}</td>"
                        for v, r in zip(row, right))
        body.append(f"<tr>{cells}</tr>")
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def _figure_html(name: str, uri: str, caption: str, wide: bool = False) -> str:
    cls = " class='wide'" if wide else ""
    return (f"<figure{cls} id='fig-{html.escape(name)}'><img src='{uri}' "
            f"alt='{html.escape(caption)}'><figcaption>{html.escape(caption)}</figcaption>"
            "</figure>")


def solution_pictures(report: Report, instance_files: Mapping[str, str]) -> dict[str, Figure]:
    """One verified solution per problem: the best job on the largest instance of at most
    :data:`PICTURE_MAX_N` agents (the smallest otherwise) whose file can still be read."""
    jobs = report.analysis.jobs
    with_solution = jobs[jobs["status"].isin(Status.members_where("has_solution"))
                         & jobs["meetings"].notna() & jobs["cost"].notna()]
    pictures: dict[str, Figure] = {}
    for problem, g in with_solution.groupby("problem", sort=True):
        small = g[g["n"] <= PICTURE_MAX_N]
        pool = small.sort_values(["n", "cost"], ascending=[False, True]) if len(small) else \
            g.sort_values(["n", "cost"])
        for row in pool.itertuples(index=False):
            path = instance_files.get(row.instance_sha256)
            if path is None or not Path(path).is_file():
                continue
            try:
                instance = read_instance(path)
                meetings = parse_json_column(pd.Series([row.meetings]))[0]
                pictures[f"solution_{problem}"] = solution_figure(instance, problem, meetings)
            except (OrderbenchError, ValueError) as exc:  # the file changed since the run
                log.info("no solution picture from %s: %s", path, exc)
                continue
            break
    return pictures


def render_html(report: Report, instance_files: Mapping[str, str] | None = None) -> str:
    """The report page (see the module docstring).

    Parameters
    ----------
    report : Report
        The report's tables.
    instance_files : mapping, optional
        Instance content SHA-256 -> file path (the store's ``instances`` table), for the
        solution pictures; without it the page has none.
    """
    title = "orderbench report"
    parts = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>{title}"
             f"</title><style>{_STYLE}</style></head><body><h1>{title}</h1>"]
    parts += [f"<p>{html.escape(line)}</p>" for line in run_lines(report)]
    shown = sections(report)
    summary, details = shown[-1], shown[:-1]
    bugs = [s for s in details if s[0].startswith("BUG")]
    for heading, table, text in [*bugs, summary]:
        parts.append(f"<h2>{html.escape(heading)}</h2><p class='note'>{html.escape(text)}</p>")
        parts.append(_table_html(table))
    parts.append("<h2>Figures</h2>")
    for name, fig in benchmark_figures(report.analysis).items():
        parts.append(_figure_html(name, figure_data_uri(fig), name.replace("_", " ")))
    pictures = solution_pictures(report, instance_files or {})
    for name, fig in pictures.items():
        caption = f"a verified {name.removeprefix('solution_')} solution"
        parts.append(_figure_html(name, figure_data_uri(fig), caption, wide=True))
    if not pictures:
        parts.append("<p class='note'>No solution picture: no stored solution whose instance "
                     "file can still be read.</p>")
    for heading, table, text in details:
        if heading.startswith("BUG"):
            continue
        parts.append(f"<h2>{html.escape(heading)}</h2>")
        if text:
            parts.append(f"<p class='note'>{html.escape(text)}</p>")
        parts.append(_table_html(table))
    parts.append("</body></html>\n")
    return "\n".join(parts)


def write_html_report(report: Report, path: str | os.PathLike[str],
                      instance_files: Mapping[str, str] | None = None) -> Path:
    """Write :func:`render_html` to ``path`` (atomically); returns the path."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out, render_html(report, instance_files))
    return out
