# FuzzyMesh: FreeCAD start-up (application side). Registers the unit tests, nothing else.
import FreeCAD

FreeCAD.__unit_test__ += ["freecad_fuzzymesh_selftest"]
