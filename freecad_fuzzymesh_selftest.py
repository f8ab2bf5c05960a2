# SPDX-License-Identifier: LGPL-2.1-or-later
"""FreeCAD's Test workbench entry: a quick self-test that meshes a box (pure unittest)."""
import unittest


class FuzzyMeshSelfTest(unittest.TestCase):
    def test_mesh_box(self):
        import Part
        import freecad_fuzzymesh as fm
        mesh = fm.mesh_shape(Part.makeBox(10, 10, 10), [fm.Uniform(spacing=2.5)])
        self.assertGreater(len(mesh.elements), 0)
        self.assertEqual(mesh.quality()["inverted"], 0)
        self.assertAlmostEqual(mesh.volume(), 1000.0, delta=1e-6)
