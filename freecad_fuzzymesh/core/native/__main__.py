# SPDX-License-Identifier: LGPL-2.1-or-later
"""python -m freecad_fuzzymesh.core.native: build every C kernel (when stale) and list them."""
from . import build_all

for path in build_all():
    print(path)
