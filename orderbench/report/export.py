"""``orderbench export``: every stored job, with its reference values and gap, as CSV and Parquet."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from orderbench.harness.jobs import HarnessError
from orderbench.harness.reference import reference_table, with_references
from orderbench.instance_io import atomic_write_text
from orderbench.report.load import load_results

EXPORT_FORMATS = ("csv", "parquet")


def export_results(results_dir: str | os.PathLike[str], out_dir: str | os.PathLike[str] | None = None,
                   formats: Sequence[str] = EXPORT_FORMATS) -> list[Path]:
    """Write ``jobs.csv`` / ``jobs.parquet`` (one row per job, plus best_known, best_bound
    and gap) and ``references.csv`` / ``references.parquet``.

    Raises
    ------
    HarnessError
        Unknown format, no store, or Parquet asked for without pyarrow installed.
    """
    for fmt in formats:
        if fmt not in EXPORT_FORMATS:
            raise HarnessError(f"unknown export format {fmt!r}; choose from {', '.join(EXPORT_FORMATS)}")
    data = load_results(results_dir)
    refs = reference_table(data.jobs, data.instances)
    jobs = with_references(data.jobs, refs)
    target = Path(out_dir) if out_dir is not None else Path(results_dir)
    target.mkdir(parents=True, exist_ok=True)
    written = []
    for fmt in formats:
        for name, table in (("jobs", jobs), ("references", refs)):
            path = target / f"{name}.{fmt}"
            if fmt == "csv":
                atomic_write_text(path, table.to_csv(index=False))
            else:
                try:
                    import pyarrow  # noqa: F401
                except ImportError:
                    raise HarnessError("Parquet export needs pyarrow: pip install "
                                       "'orderbench[parquet]' (or --format csv)") from None
                table.to_parquet(path, index=False)
            written.append(path)
    return written
