"""The command line: parse, call the library, print. Nothing in the library imports this package."""

from .app import app, main, run

__all__ = ["app", "main", "run"]
