"""The ``kitecosim`` command line, on top of every other layer: one module per verb group
and every figure in :mod:`orchestrator.cli.plots`. ``python -m orchestrator.cli`` runs it too."""

from orchestrator.cli.main import main

__all__ = ["main"]
