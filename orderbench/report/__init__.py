"""Reports on a results store: tables (pandas), Markdown/LaTeX/CSV text, exports.

- :mod:`~orderbench.report.load`: the store as DataFrames;
- :mod:`~orderbench.report.tables`: summary per solver and problem, per-size breakdown, wins,
  the shifted geometric mean;
- :mod:`~orderbench.report.profiles`: Dolan-Moré performance profile points;
- :mod:`~orderbench.report.formatting`: Markdown and LaTeX tables;
- :mod:`~orderbench.report.report`: the assembled report and where it is written;
- :mod:`~orderbench.report.export`: CSV and Parquet exports.
"""

from orderbench.report.report import (
    FORMATS,
    Report,
    build_report,
    render,
    report_from_store,
    write_report,
)

__all__ = ["FORMATS", "Report", "build_report", "render", "report_from_store", "write_report"]
