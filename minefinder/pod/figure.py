"""The study's figures written into its folder: ``pod.png`` and ``roc.png``."""

from __future__ import annotations

from pathlib import Path


def write_figures(result, folder) -> list[Path]:
    """Draw POD against depth and the ROC of ``result`` (a :class:`~minefinder.pod.PodResult`) into ``folder``."""
    from ..plotting import save_figure
    from ..plotting.pod import pod_figure, roc_figure
    from .study import CONFIDENCE

    folder = Path(folder)
    paths = [save_figure(pod_figure(result.cells, false_alarm=result.false_alarm, confidence=CONFIDENCE),
                         folder / "pod.png")]
    if result.roc_depth is not None and result.roc.get("threshold"):
        paths.append(save_figure(roc_figure(result.roc, depth=result.roc_depth, false_alarm=result.false_alarm),
                                 folder / "roc.png"))
    return paths
