"""``python -m dancebench``: the same command line as the ``dancebench`` script."""

import sys

from dancebench.cli import main

sys.exit(main())
