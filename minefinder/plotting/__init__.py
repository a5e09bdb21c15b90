"""Pictures of surface signals, estimates, calibration tables, chain snapshots and the accuracy-cost study.

Every ``plot_*`` function draws on the axes it is given (``ax=None`` creates a new figure) and returns the
axes, so panels compose freely::

    import matplotlib.pyplot as plt
    from minefinder import plotting

    fig, (a, b) = plt.subplots(1, 2)
    plotting.plot_table_laws(table, ax=a)
    plotting.plot_local_slope(table, ax=b)
    plotting.save_figure(fig, "laws.png")

:func:`signal_report` and :func:`table_report` build the multi-panel figures of ``minefinder plot signal`` and
``minefinder plot table``; :func:`save_figure` writes a figure atomically (complete file or none).

Plotting draws what it is handed and computes no physics: the pristine response, the table's echo and the
fitted laws come from :mod:`minefinder.tables.model`, :mod:`minefinder.inversion` and the table. Quantities are
in the paper's program units; velocity is positive upward. matplotlib is imported inside the functions, and
neither numba nor the simulator is needed: plotting a recorded signal against a table needs no compiled code.

Modules: :mod:`._style` (labels, colours, :func:`save_figure`), :mod:`.signal` (records and estimates),
:mod:`.table` (a table's laws), :mod:`.snapshots` (the chain), :mod:`.study` (the accuracy-cost figure).
"""

from ._style import DEPTH_LABEL, LAW_LABELS, PAPER_VALUES, TIME_LABEL, VELOCITY_LABEL, save_figure
from .record import estimate_figure, estimate_record_figure, plot_echo, plot_posterior, plot_signal, signal_report
from .snapshots import plot_snapshots, snapshot_times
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
    "as_table",
    "save_figure",
    "accuracy_cost_figure",
]
