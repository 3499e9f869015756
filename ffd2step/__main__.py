"""``python -m ffd2step``: the command line, under its supervisor (:mod:`.supervisor`)."""

import sys

from .supervisor import main

sys.exit(main())
