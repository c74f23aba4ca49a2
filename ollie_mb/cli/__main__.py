"""``python -m ollie_mb.cli``: the ``ollie-mb`` command."""

import sys

from . import main

sys.exit(main())
