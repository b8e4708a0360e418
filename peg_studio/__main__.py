"""`python -m peg_studio` is the same as the `peg-studio` command."""

import sys

from peg_studio.cli import main

sys.exit(main())
