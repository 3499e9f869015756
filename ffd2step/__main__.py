"""``python -m ffd2step``: the command line."""

import sys

from .cli import main

sys.exit(main())
