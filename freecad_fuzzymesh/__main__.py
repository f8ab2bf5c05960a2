# SPDX-License-Identifier: LGPL-2.1-or-later
"""``python3 -m freecad_fuzzymesh mesh part.step --spacing 4 -o part.inp`` (see cli.py)."""
import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main())
