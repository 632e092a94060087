"""``python -m rbsl_lab.cli``: the same as the ``rbsl-lab`` command."""

import sys

from rbsl_lab.cli import main

sys.exit(main())
