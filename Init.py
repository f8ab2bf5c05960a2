# SPDX-License-Identifier: LGPL-2.1-or-later
# FuzzyMesh: FreeCAD start-up (application side). Registers the unit tests, nothing else.
import FreeCAD

FreeCAD.__unit_test__ += ["freecad_fuzzymesh_selftest"]
