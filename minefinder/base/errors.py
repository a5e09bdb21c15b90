"""Typed exceptions of minefinder.

Every error a user can cause by bad input derives from :class:`MinefinderError`; the command line turns
it into one line on stderr and exit code 2. An error about one argument of a library call names that
argument in ``parameter`` (its Python name, e.g. ``"n_jobs"``); the command line uses it to name the flag.
"""


class MinefinderError(ValueError):
    """Base class of all errors caused by bad input (scene, signal, table, arguments).

    Parameters
    ----------
    message : str
        One line saying what is wrong, in terms of the library's own names.
    parameter : str, optional
        The Python name of the argument at fault, if the error is about one argument.
    """

    def __init__(self, message: str = "", *, parameter: str | None = None):
        super().__init__(message)
        self.parameter = parameter


class SceneError(MinefinderError):
    """A scene file or scene value is invalid; the message names the field."""


class SignalError(MinefinderError):
    """A recorded signal file is unreadable or malformed."""


class TableError(MinefinderError):
    """A calibration table is missing, corrupt, foreign or of an unknown schema."""


class CalibrationError(MinefinderError):
    """A calibration spec or its arguments are invalid."""


class EstimateError(MinefinderError):
    """An estimate cannot be made or would not be trustworthy."""


class LimitError(MinefinderError):
    """A run or an input would exceed a size limit (memory, work, file size); the message gives the numbers."""


class OutputError(MinefinderError):
    """An output path cannot be written safely (a symbolic link, a directory, an input, another output, a
    missing directory); the message names the path."""


class MissingDependencyError(MinefinderError, ImportError):
    """A call needs an optional package that is not installed; the message names it and what works without it.
    Also an :class:`ImportError`, so ``except ImportError`` catches it."""


class MinefinderNote(UserWarning):
    """Something a user should know that changes no number (issued with :func:`warnings.warn`); the command
    line prints each as one line ``note: …``."""
