"""``python -m workbench`` (and ``torchrun -m workbench``) = the ``workbench`` command."""

import sys

from workbench.cli import main

sys.exit(main())
