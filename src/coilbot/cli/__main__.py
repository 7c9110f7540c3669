import sys

from coilbot.cli import main

sys.exit(main())
