"""python -m eomgen: the command-line interface (eomgen.derive.cli)."""

import sys

from .derive.cli import main

sys.exit(main())
