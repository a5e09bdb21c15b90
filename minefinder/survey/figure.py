"""The survey's map: its geometry resolved here, the drawing in :mod:`minefinder.plotting.survey`."""

from __future__ import annotations

from pathlib import Path


def map_figure(result):
    """The map figure of a :class:`~minefinder.survey.SurveyResult`."""
    from ..plotting.survey import survey_map_figure

    lay = result.layout
    label = {"x": "position x", "y": "position y"}.get(lay.label, lay.label)
    return survey_map_figure(result.records, result.objects, kind=lay.kind, along=lay.along, along_label=label)


def write_map(result, out=None) -> Path:
    """Draw the map of ``result`` to ``out`` (default ``<folder>/map.png``), atomically."""
    from ..plotting import save_figure

    return save_figure(map_figure(result), Path(result.folder) / "map.png" if out is None else out)
