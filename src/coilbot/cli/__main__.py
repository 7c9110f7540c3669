"""``python -m coilbot.cli``: the same CLI as the ``coilbot`` script."""

import sys

from coilbot.cli import main

sys.exit(main())
