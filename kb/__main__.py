"""``python -m linkkb``: the command line (so ``torchrun -m linkkb train ... --distributed`` works)."""

import sys

from .cli import main

sys.exit(main())
