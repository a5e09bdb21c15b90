"""House style of minefinder's figures: axis labels, the paper's exponents, colours, and the atomic save.

Quantities are in the paper's program units (length 1e-5 m, time 1.0102e-3 s, velocity ≈ 9.9e-3 m/s);
velocity is positive upward, as everywhere in minefinder.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..base.errors import MinefinderError

#: Exponents the founding paper states (Hong & Kim), by contact exponent n; used to annotate plots.
PAPER_VALUES = {
    2.5: {"alpha": 0.250, "beta": 0.167, "alpha_plus_beta": 0.417},
    3.0: {"alpha_plus_beta": 0.378},
}
#: How each law is named on plots.
LAW_LABELS = {"alpha": "α", "beta": "β", "alpha_plus_beta": "α+β"}
LAW_YLABELS = {"alpha": r"$v(d)/v_i$", "beta": r"$|v_b/v(d_i)|$", "alpha_plus_beta": r"$|v_r|/v_i$"}
LAW_MARKERS = {"alpha": "o", "beta": "^", "alpha_plus_beta": "s"}
TIME_LABEL = "time t (program units, 1.0102 ms)"
VELOCITY_LABEL = "velocity of grain 1, up > 0 (program units)"
DEPTH_LABEL = "depth d (grain index from the top)"



def legend_outside(ax, *, where="right", **kwargs):
    """A legend beside the axes (``"right"``) or under them (``"below"``), where it cannot cover data.

    Returns
    -------
    matplotlib.legend.Legend or None
        None when nothing carries a label.
    """
    handles, labels = ax.get_legend_handles_labels()
    if not handles:
        return None
    kwargs.setdefault("fontsize", 7.5)
    kwargs.setdefault("framealpha", 0.9)
    if where == "right":
        return ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, **kwargs)
    # Under the x label: anchored in axes coordinates below the tick labels.
    return ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), borderaxespad=0.0, **kwargs)


def axes_or_new(ax, figsize=(7.0, 4.2)):
    """``ax``, or the axes of a new constrained-layout figure of ``figsize`` (inches) when it is None."""
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt

    _, ax = plt.subplots(figsize=figsize, layout="constrained")
    return ax


def paper_values(exponent) -> dict:
    """The paper's exponents (:data:`PAPER_VALUES`) for the contact exponent ``exponent``; empty if it has none."""
    for n, vals in PAPER_VALUES.items():
        if exponent is not None and math.isclose(float(exponent), n, abs_tol=1e-9):
            return vals
    return {}


def vi_colors(n):
    """``n`` colours (at least one) along viridis, one per impulse velocity."""
    import matplotlib as mpl

    cmap = mpl.colormaps["viridis"]
    return [cmap(x) for x in np.linspace(0.1, 0.8, max(n, 1))]


def format_interval(value, ci):
    """``value`` with its interval ``ci = (lo, hi)`` to three decimals (``n/a`` without a value)."""
    if value is None:
        return "n/a"
    if ci is None or any(c is None or not math.isfinite(c) for c in ci):
        return f"{value:.3f}"
    return f"{value:.3f} [{ci[0]:.3f}, {ci[1]:.3f}]"


def save_figure(fig, out, *, dpi: int = 110) -> Path:
    """Write ``fig`` to ``out`` atomically (format from the suffix) and close it.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    out : path
        Destination; its directory must exist. The suffix picks the format (``.png``, ``.pdf``, ``.svg``...).
    dpi : int
        Resolution of raster formats.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    MinefinderError
        An output format matplotlib cannot write.
        The file cannot be written (missing directory, permissions): the message names ``out``; nothing is
        left behind.
    """
    import matplotlib.pyplot as plt

    from ..base.atomic import atomic_path

    out = Path(out)
    fmt = out.suffix.lower().lstrip(".")
    supported = fig.canvas.get_supported_filetypes()
    if fmt not in supported:
        plt.close(fig)
        raise MinefinderError(f"cannot write a figure to {str(out)!r}: unknown format {fmt or '(no suffix)'!r} "
                              f"(use one of {', '.join(sorted(supported))})")
    try:
        with atomic_path(out) as tmp:
            fig.savefig(tmp, dpi=dpi, format=fmt)
    except OSError as exc:
        # The message names the user's path, never the temporary file the write went through.
        parent = out.parent if str(out.parent) else Path(".")
        reason = (f"directory {str(parent)!r} does not exist" if not parent.is_dir()
                  else exc.strerror or type(exc).__name__)
        raise MinefinderError(f"cannot write the figure {str(out)!r}: {reason}") from None
    finally:
        plt.close(fig)
    return out
