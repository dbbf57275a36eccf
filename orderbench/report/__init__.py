"""Reports on a results store: tables (pandas), Markdown/LaTeX/CSV text, exports.

One pipeline, each step once: :func:`load_results` reads the store,
:func:`analyse` derives every frame the outputs share (an :class:`Analysis`), and the
report, the exports and the figures (:mod:`orderbench.plots.benchmark_figures`) only read
that analysis::

    analysis = analyse(load_results("results"))
    print(render(build_report(analysis), "md"))

- :mod:`~orderbench.report.load`: the store as DataFrames;
- :mod:`~orderbench.report.references`: best known values and bounds, gaps, bound
  violations (pure functions of frames);
- :mod:`~orderbench.report.analysis`: the analysis step and its :class:`Analysis`;
- :mod:`~orderbench.report.tables`: summary per solver and problem, per-size breakdown, wins,
  the shifted geometric mean;
- :mod:`~orderbench.report.profiles`: Dolan-Moré performance profile points;
- :mod:`~orderbench.report.formatting`: Markdown and LaTeX tables;
- :mod:`~orderbench.report.report`: the assembled report and where it is written;
- :mod:`~orderbench.report.export`: CSV and Parquet exports.
"""

from orderbench.report.analysis import Analysis, analyse
from orderbench.report.export import EXPORT_FORMATS, export_analysis
from orderbench.report.load import ResultsData, load_results
from orderbench.report.report import FORMATS, Report, build_report, render, write_report

__all__ = ["EXPORT_FORMATS", "FORMATS", "Analysis", "Report", "ResultsData", "analyse",
           "build_report", "export_analysis", "load_results", "render", "write_report"]
