"""Pictures of surface signals, estimates, calibration tables, chain snapshots and the accuracy-cost study.

Every ``plot_*`` function draws on the axes it is given (``ax=None`` creates a new figure) and returns the
axes, so panels compose freely::

    import matplotlib.pyplot as plt
    from minefinder import plotting

    fig, (a, b) = plt.subplots(1, 2)
    plotting.plot_table_laws(table, ax=a)
    plotting.plot_local_slope(table, ax=b)
    plotting.save_figure(fig, "laws.png")

:func:`estimate_record_figure` (the figure of an estimate: ``minefinder estimate --plot`` and ``minefinder plot
signal --estimate``) and :func:`table_report` (``minefinder plot table``) build the multi-panel figures;
:func:`save_figure` writes a figure atomically (complete file or none). ``signal_report`` and
``estimate_figure`` are deprecated aliases of :func:`estimate_record_figure`, kept for one release.

Plotting draws what it is handed and computes no physics: it never runs an estimate or a simulation. The
pristine response and the fitted model come with the estimate (:attr:`minefinder.inversion.Estimate.curves`;
the caller evaluates the model), the table's echo and the fitted laws from :mod:`minefinder.tables.model` and
the table. Quantities are in the paper's program units unless a figure is given scales and labels; velocity is
positive upward. matplotlib is imported inside the functions, and neither numba nor the simulator is needed.

Modules: :mod:`._style` (labels, colours, :func:`save_figure`), :mod:`.record` (records and estimates),
:mod:`.table` (a table's laws), :mod:`.snapshots` (the chain), :mod:`.study` (the accuracy-cost figure).
"""

from ._style import DEPTH_LABEL, LAW_LABELS, PAPER_VALUES, TIME_LABEL, VELOCITY_LABEL, save_figure
from .record import (estimate_figure, estimate_record_figure, grains_text, plot_echo, plot_posterior, plot_signal,
                     signal_report, status_line)
from .snapshots import drawn_times_note, plot_snapshots, snapshot_times
from .study import accuracy_cost_figure
from .table import as_table, plot_local_slope, plot_loglog_fit, plot_table_laws, table_report

__all__ = [
    "PAPER_VALUES",
    "LAW_LABELS",
    "TIME_LABEL",
    "VELOCITY_LABEL",
    "DEPTH_LABEL",
    "plot_signal",
    "plot_echo",
    "plot_posterior",
    "plot_table_laws",
    "plot_local_slope",
    "plot_snapshots",
    "plot_loglog_fit",
    "signal_report",
    "estimate_figure",
    "estimate_record_figure",
    "table_report",
    "snapshot_times",
    "drawn_times_note",
    "as_table",
    "save_figure",
    "accuracy_cost_figure",
    "status_line",
    "grains_text",
]
