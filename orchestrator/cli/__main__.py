"""``python -m orchestrator.cli``: the ``kitecosim`` command."""

import sys

from orchestrator.cli.main import main

sys.exit(main())
