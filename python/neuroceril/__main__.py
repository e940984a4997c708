"""`python -m neuroceril`: the command line (see neuroceril.cli)."""

import sys

from .cli import main

sys.exit(main())
