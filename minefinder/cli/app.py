"""The ``minefinder`` command line (typer): the app, its commands, and the one place errors become exit 2.

Results go to stdout (``--json`` output can be piped), messages and progress bars to stderr. Every error a
user can cause prints one line ``error: …`` on stderr and exits with code 2. The command modules import the
library inside their functions, so ``--help`` loads neither numba nor matplotlib.
"""

from __future__ import annotations

import atexit
import os
import shutil
import sys
import tempfile
import warnings
from pathlib import Path
from typing import Annotated, Optional

import typer

from .. import __version__
from ..base.errors import MinefinderError
from . import bench, calibrate, demo, estimate, plot, simulate, units
from . import export, plot_survey, pod, survey
from ._output import err

app = typer.Typer(
    name="minefinder",
    help="Find objects buried in a granular chain by pulse-echo: simulate, calibrate, estimate.",
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)


def _print_version(value: bool) -> None:
    if value:
        print(f"minefinder {__version__}")
        raise typer.Exit()


@app.callback()
def _main(
    version: Annotated[Optional[bool], typer.Option("--version", callback=_print_version, is_eager=True,
                                                    help="Print the version and exit.")] = None,
) -> None:
    """Find objects buried in a granular chain by pulse-echo: simulate, calibrate, estimate."""


app.command("simulate")(simulate.simulate)
app.command("demo")(demo.demo)
app.command("calibrate")(calibrate.calibrate_command)
app.add_typer(calibrate.table_app, name="table")
app.command("estimate")(estimate.estimate)
app.command("units")(units.units)
app.add_typer(bench.bench_app, name="bench")
plot.plot_app.command("survey")(plot_survey.plot_survey)
app.add_typer(plot.plot_app, name="plot")
app.command("survey")(survey.survey_command)
app.command("pod")(pod.pod_command)
app.add_typer(export.export_app, name="export")


def run(argv: list[str] | None = None) -> int:
    """Run the CLI on ``argv`` and return the exit code; errors become one line on stderr and code 2.

    numpy runtime warnings (overflow, invalid value) never reach stderr in Python's two-line form: after
    an error they are dropped (the error says what is wrong), after a success each distinct one is one line
    ``warning: numerical: …``. The library's notes (:class:`~minefinder.base.errors.MinefinderNote`) are one line
    ``note: …`` each after a success (after an error, the error is the one line).
    """
    from ..base.errors import MinefinderNote

    _writable_matplotlib_dirs()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RuntimeWarning)
        warnings.simplefilter("always", MinefinderNote)
        code = _run(argv)
    notes = dict.fromkeys(str(w.message) for w in caught if issubclass(w.category, MinefinderNote))
    caught = [w for w in caught if not issubclass(w.category, MinefinderNote)]
    if code == 0:
        for text in notes:
            err(f"note: {_one_line(text)}")
        for text in dict.fromkeys(str(w.message) for w in caught if issubclass(w.category, RuntimeWarning)):
            err(f"warning: numerical: {_one_line(text)}")
    for w in caught:       # anything else keeps Python's own handling
        if not issubclass(w.category, RuntimeWarning):
            warnings.showwarning(w.message, w.category, w.filename, w.lineno)
    return code


def _one_line(text: str, limit: int = 500) -> str:
    text = " ".join(str(text).split("\n"))
    return text if len(text) <= limit else text[: limit - 1] + "…"


def _writable_matplotlib_dirs() -> None:
    """Point ``MPLCONFIGDIR`` at a private temporary folder when matplotlib's configured folders are not writable.

    matplotlib would make one itself, but says so in two lines on stderr (and again in every process): they
    would break the one-line error rule and clutter normal output. The folder is removed at exit. Nothing is
    changed once matplotlib is imported (it has chosen its folders) or when its folders are writable.
    """
    if "matplotlib" in sys.modules:
        return
    given = os.environ.get("MPLCONFIGDIR")
    if given:
        folders = [Path(given)]
    else:
        home = Path.home()
        folders = [Path(os.environ.get("XDG_CONFIG_HOME") or home / ".config") / "matplotlib",
                   Path(os.environ.get("XDG_CACHE_HOME") or home / ".cache") / "matplotlib"]
    if all(_usable_folder(f) for f in folders):
        return
    private = tempfile.mkdtemp(prefix="minefinder-matplotlib-")
    atexit.register(shutil.rmtree, private, ignore_errors=True)
    os.environ["MPLCONFIGDIR"] = private


def _usable_folder(folder: Path) -> bool:
    """Whether ``folder`` is (or can be made) a writable directory, as matplotlib tests it."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return False
    return folder.is_dir() and os.access(folder, os.W_OK)


#: Parameters that name a file or folder a command writes: "-" there would make a file named "-".
OUTPUT_PARAMETERS = ("out", "plot", "snapshots")


def _refuse_dash(ctx, param, value, then=None):
    if value is not None and os.fspath(value) == "-":
        raise typer.BadParameter("'-' (standard output) cannot be written to; give a file name", ctx=ctx,
                                 param=param)
    return then(ctx, param, value) if then is not None else value


def _command():
    """The click command of :data:`app`, every output parameter refusing ``-`` as its value."""
    import functools

    root = typer.main.get_command(app)
    pending = [root]
    while pending:
        cmd = pending.pop()
        pending.extend(getattr(cmd, "commands", {}).values())
        for param in cmd.params:
            if param.name in OUTPUT_PARAMETERS:
                param.callback = functools.partial(_refuse_dash, then=param.callback)
    return root


def _run(argv: list[str] | None) -> int:
    try:
        rv = _command()(args=argv, prog_name="minefinder", standalone_mode=False)
    except typer.Exit as exc:
        return int(exc.exit_code)
    except typer.Abort:
        err("error: aborted")
        return 130
    except typer.TyperException as exc:   # usage errors: unknown option, bad value, missing argument
        if type(exc).__name__ == "NoArgsIsHelpError":
            app(args=["--help"], prog_name="minefinder", standalone_mode=False)
            return 0
        err(f"error: {exc.format_message()}".replace("\n", " "))
        return 2
    except MinefinderError as exc:
        err(f"error: {error_line(exc)}")
        return 2
    except OSError as exc:   # the writers name the user's path; anything else says what failed at least
        where = f": {_one_line(repr(str(exc.filename)), 200)}" if getattr(exc, "filename", None) else ""
        err(f"error: {_one_line(exc.strerror or str(exc) or type(exc).__name__)}{where}")
        return 2
    except MemoryError:
        err("error: out of memory (a limit of this machine or of RLIMIT_AS; see --max-memory)")
        return 2
    except RecursionError:
        err("error: input nested too deeply")
        return 2
    except KeyboardInterrupt:
        err("error: interrupted")
        return 130
    return rv if isinstance(rv, int) else 0


def error_line(exc: MinefinderError) -> str:
    """The one line printed for a library error: its message, with the flag named when it is about one."""
    text = _one_line(str(exc), 2000) if str(exc) else type(exc).__name__
    parameter = getattr(exc, "parameter", None)
    if parameter:
        flag = "--" + parameter.replace("_", "-")
        if flag not in text:
            text = f"{flag}: {text}"
    return text


def main() -> None:
    """Console-script entry point."""
    sys.exit(run())
