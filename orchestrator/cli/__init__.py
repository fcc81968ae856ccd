"""The ``kitecosim`` command line, on top of every other layer: one module per verb group
and one module of figures. ``python -m orchestrator.cli`` runs it too."""

from orchestrator.cli.main import main

__all__ = ["main"]
