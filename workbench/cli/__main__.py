"""``python -m workbench.cli``: the same as ``workbench``."""

import sys

from workbench.cli import main

sys.exit(main())
