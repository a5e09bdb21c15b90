"""``minefinder export``: a scene for another simulator (``export lammps``: a LAMMPS input deck).

The deck's mapping lives in :mod:`minefinder.io.lammps_deck`; this module only parses options and reports.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from ._output import emit_json, err

export_app = typer.Typer(help="Export a scene for another simulator.", no_args_is_help=True,
                         add_completion=False, rich_markup_mode=None)


@export_app.command("lammps")
def export_lammps(
    scene_path: Annotated[Path, typer.Argument(help="Scene file (TOML).", show_default=False)],
    out: Annotated[Path, typer.Option("--out", "-o", metavar="<folder>", file_okay=False,
                                      help="Folder for the deck (in.chain); made if missing.")],
    dt: Annotated[Optional[float], typer.Option(help="LAMMPS timestep in the scene's time units (shortened to "
                                                     "divide the sample interval).  [default: 0.02 of velocity "
                                                     "Verlet's stability limit]", show_default=False)] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print a JSON summary on stdout.")] = False,
):
    """Write a LAMMPS input deck of the scene: the same chain at its static equilibrium, Hertz contacts
    (pair_style granular), gravity, the wall, the impulse, and grain 1's vz printed every sample interval.

    Run it with `lmp -in OUT/in.chain` (from any folder); `minefinder estimate` reads the record it prints
    (record.txt in the working folder).
    """
    from ..base.atomic import check_output_folder
    from ..io.lammps_deck import DECK_NAME, RECORD_NAME, write_deck
    from ..scene.schema import Scene

    check_output_folder(out, [DECK_NAME], parameter="out")
    scene = Scene.from_toml(scene_path)
    deck, path = write_deck(scene, out, dt=dt)
    summary = {"deck": str(path), "record": RECORD_NAME, "units": deck.units, "atoms": deck.atoms,
               "types": deck.types, "dt": deck.dt, "steps": deck.steps, "sample_every": deck.sample_every,
               "damping_model": deck.damping_model, "columns": list(deck.columns),
               "pair_constants": [{"types": [i, j], "k_n": k, "eta_n0": eta} for i, j, k, eta in deck.pair_constants],
               "wall_constants": None if deck.wall_constants is None else
               {"k_n": deck.wall_constants[0], "eta_n0": deck.wall_constants[1]}}
    if as_json:
        emit_json(summary)
    else:
        err(f"wrote {path} (units {deck.units}, {deck.atoms} atoms of {deck.types} types, dt = {deck.dt:.6g}, "
            f"{deck.steps} steps, grain 1's vz every {deck.sample_every} steps into {RECORD_NAME})")
