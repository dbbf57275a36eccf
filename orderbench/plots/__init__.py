"""Figures, one function per module: ``plot_x(data, ax=None)`` returns the matplotlib Axes.

Library code never shows a window; the CLI saves figures to files.
"""
