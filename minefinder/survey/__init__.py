"""Surveys: many probes' records estimated once each, joined into a map of what is buried.

:func:`run` estimates every record of a line or grid of probes (on one core, a process pool or a dask cluster,
resumable), writes ``results.csv``, ``results.jsonl``, ``objects.csv`` and ``map.png`` into its folder and returns
a :class:`SurveyResult`. Modules: :mod:`.inputs` (records, positions, options, keys), :mod:`.task` (one record),
:mod:`.folder` (the output folder), :mod:`.objects` (geometry, joining), :mod:`.result` (rows and files),
:mod:`.figure` (the map), :mod:`.run`.
"""

from .figure import map_figure, write_map
from .inputs import OPTIONS, SurveyRecord, read_manifest, read_positions
from .objects import Layout, join_objects, layout
from .result import RESULT_COLUMNS, SurveyResult, build_result, read_results
from .run import run

__all__ = ["OPTIONS", "RESULT_COLUMNS", "Layout", "SurveyRecord", "SurveyResult", "build_result", "join_objects",
           "layout", "map_figure", "read_manifest", "read_positions", "read_results", "run", "write_map"]
