"""Tables as Markdown and LaTeX text (no tabulate/jinja2 dependency for two simple formats)."""

from __future__ import annotations

import math
from typing import Any

import pandas as pd

_LATEX_SPECIAL = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#",
                  "_": r"\_", "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}",
                  "^": r"\textasciicircum{}"}


def format_cell(value: Any, float_format: str = "{:.4g}") -> str:
    """A cell as text: '-' for missing, 'inf' for infinity, floats compact."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        if math.isnan(value):
            return "-"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return float_format.format(value)
    try:
        if pd.isna(value):
            return "-"
    except (TypeError, ValueError):
        pass
    return str(value)


def to_markdown(df: pd.DataFrame, float_format: str = "{:.4g}") -> str:
    """A GitHub-flavoured Markdown table; numeric columns right-aligned."""
    if df.empty:
        return "_(none)_\n"
    cols = [str(c) for c in df.columns]
    numeric = [pd.api.types.is_numeric_dtype(df[c]) for c in df.columns]
    cells = [[format_cell(v, float_format) for v in row] for row in df.itertuples(index=False)]
    widths = [max(len(c), *(len(r[k]) for r in cells)) for k, c in enumerate(cols)]

    def line(items: list[str]) -> str:
        out = [it.rjust(w) if num else it.ljust(w) for it, w, num in zip(items, widths, numeric)]
        return "| " + " | ".join(out) + " |"

    sep = "|" + "|".join(("-" * (w + 1) + ":") if num else ("-" * (w + 2))
                         for w, num in zip(widths, numeric)) + "|"
    return "\n".join([line(cols), sep, *(line(r) for r in cells)]) + "\n"


def latex_escape(text: str) -> str:
    """Escape LaTeX's special characters."""
    return "".join(_LATEX_SPECIAL.get(ch, ch) for ch in text)


def to_latex(df: pd.DataFrame, float_format: str = "{:.4g}", caption: str | None = None) -> str:
    """A booktabs ``tabular`` (inside a ``table`` when a caption is given)."""
    numeric = [pd.api.types.is_numeric_dtype(df[c]) for c in df.columns]
    spec = "".join("r" if num else "l" for num in numeric)
    lines = [rf"\begin{{tabular}}{{{spec}}}", r"\toprule",
             " & ".join(latex_escape(str(c)) for c in df.columns) + r" \\", r"\midrule"]
    for row in df.itertuples(index=False):
        lines.append(" & ".join(latex_escape(format_cell(v, float_format)) for v in row) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}"]
    body = "\n".join(lines)
    if caption:
        body = "\n".join([r"\begin{table}[ht]", r"\centering", body,
                          rf"\caption{{{latex_escape(caption)}}}", r"\end{table}"])
    return body + "\n"
