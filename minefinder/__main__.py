"""``python -m minefinder``: the command line."""

from .cli import main

main()
