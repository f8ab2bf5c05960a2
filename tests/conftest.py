# SPDX-License-Identifier: LGPL-2.1-or-later
"""Shared test set-up: the repository on sys.path, and FreeCAD importable when installed.

Pure-core tests (tests/core) need numpy and scipy, no FreeCAD; the others import FreeCAD, Part
and Fem.
"""
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

try:
    from freecad_fuzzymesh import freecad_env
    freecad_env.ensure()
except Exception:  # FreeCAD absent: only tests/core can run, the others fail on import
    pass
