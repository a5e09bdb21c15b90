"""``minefinder plot survey FOLDER``: the map of a survey, redrawn from its results.jsonl."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from ._output import err


def plot_survey(
    folder: Annotated[Path, typer.Argument(help="A survey's output folder (minefinder survey --out).",
                                           show_default=False)],
    out: Annotated[Optional[Path], typer.Option("--out", "-o", help="Picture to write (.png, .pdf, .svg).  "
                                                "[default: FOLDER/map.png]", show_default=False)] = None,
    depth_tolerance: Annotated[float, typer.Option(help="Grains by which depth intervals are widened when "
                                                   "neighbouring probes are joined into objects.")] = 0.5,
):
    """Draw a survey's map: depth against position for a line, a plan view for a grid."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    from ..base.atomic import check_outputs
    from ..survey import build_result, read_results, write_map

    target = Path(folder) / "map.png" if out is None else out
    check_outputs({"out": target})
    result = build_result(folder, read_results(folder), depth_tolerance=depth_tolerance)
    write_map(result, target)
    err(f"wrote {target}")
