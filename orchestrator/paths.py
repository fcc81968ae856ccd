"""Where the package's checkout is: the root every default folder hangs from.

Neutral ground for every layer (see ``docs/architecture.md``): it knows no unit, no kite
and no study.
"""

from __future__ import annotations

from pathlib import Path

#: the repository (``models/``, ``fmus/``, ``build/``, ``systems/`` are below it)
REPO_ROOT = Path(__file__).resolve().parent.parent
