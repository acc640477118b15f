"""``python -m linkkb``: the command line (so ``torchrun -m linkkb train ... --distributed`` works)."""

import sys

from linkkb.app.cli import main

sys.exit(main())
