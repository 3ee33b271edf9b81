"""The ``arplace`` command line.

The ``arplace`` command line: one module per command group, options shared through
:mod:`arplace_drake.cli.common`. ``python -m arplace_drake.cli`` runs it too.
"""

from arplace_drake.cli.app import build_parser, main

__all__ = ["build_parser", "main"]
