"""``python -m ffd2step``: the command line, under its supervisor (:mod:`.supervisor`)."""

import sys

from .cli.supervisor import main

sys.exit(main())
