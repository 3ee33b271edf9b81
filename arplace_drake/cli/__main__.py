"""``python -m arplace_drake.cli``."""

import sys

from arplace_drake.cli.app import main

sys.exit(main())
