"""The image types every figure-writing command accepts, checked before any work."""

from __future__ import annotations

from pathlib import Path

from orderbench.errors import OrderbenchError

#: Matplotlib writes these without extra packages; SVG and PDF are vector, for papers.
FIGURE_SUFFIXES = (".png", ".svg", ".pdf")


def figure_path(path: str | Path) -> Path:
    """``path`` as a Path, or a one-line error if its suffix is not an image type we write."""
    out = Path(path)
    if out.suffix.lower() not in FIGURE_SUFFIXES:
        raise OrderbenchError(f"{out}: unknown image type {out.suffix or '(none)'!r}; "
                              f"use one of {', '.join(FIGURE_SUFFIXES)}")
    return out
