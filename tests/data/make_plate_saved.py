# SPDX-License-Identifier: LGPL-2.1-or-later
"""Write tests/data/plate_saved_0.20.FCStd: a plate with a hole, a FuzzyMesh mesh object with a
Hole pattern object, and a solved CalculiX analysis (fixed end, 10 kN on the other).

It was run once with FreeCAD 0.20.2 (Debian 12) to make the file that
tests/e2e/test_saved_document.py opens, recomputes and solves on every FreeCAD line:

    /usr/bin/python3 tests/data/make_plate_saved.py
"""
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, ROOT)

from freecad_fuzzymesh import compat, freecad_env  # noqa: E402

FreeCAD = freecad_env.ensure()
import Part  # noqa: E402

import freecad_fuzzymesh as fm  # noqa: E402
from freecad_fuzzymesh.app.patternobject import make_pattern  # noqa: E402
from freecad_fuzzymesh.fem import analysis as an  # noqa: E402

PATH = os.path.join(HERE, "plate_saved_%d.%d.FCStd" % compat.freecad_version()[:2])


def main():
    doc = FreeCAD.newDocument("PlateSaved")
    part = doc.addObject("Part::Feature", "Plate")
    part.Shape = Part.makeBox(100, 40, 10).cut(Part.makeCylinder(5, 10, FreeCAD.Vector(50, 20, 0)))
    doc.recompute()
    shape = part.Shape
    obj = fm.make_mesh(doc, part, [fm.Uniform(spacing=8.0)], order=2)
    rim = next("Edge%d" % (i + 1) for i, e in enumerate(shape.Edges)
               if isinstance(e.Curve, Part.Circle) and abs(e.Vertexes[0].Point.z - 10) < 1e-6)
    make_pattern(doc, obj, "Hole", (part, rim), spacing=2.0, extent=10.0, depth=10.0)
    doc.recompute()
    fixed = an.faces_where(shape, lambda c: abs(c.x) < 1e-6)
    loaded = an.faces_where(shape, lambda c: abs(c.x - 100.0) < 1e-6)
    along_x = next("Edge%d" % (i + 1) for i, e in enumerate(shape.Edges)
                   if isinstance(e.Curve, Part.Line)
                   and abs((e.Vertexes[-1].Point - e.Vertexes[0].Point).normalize().x) > 0.999)
    analysis = an.static_analysis(doc, part, obj, fixed=fixed, force="10 kN", force_faces=loaded,
                                  force_direction_edge=along_x)
    doc.getObject("ConstraintForce").Reversed = (
        shape.getElement(along_x).Vertexes[-1].Point.x < shape.getElement(along_x).Vertexes[0].Point.x)
    doc.recompute()
    result = an.run_ccx(analysis)
    print("%s: %d nodes, max von Mises %.2f MPa, FreeCAD %s" % (
        PATH, obj.FemMesh.NodeCount, an.max_von_mises(result),
        ".".join(map(str, compat.freecad_version()))))
    doc.saveAs(PATH)
    return 0


if __name__ == "__main__":
    sys.exit(main())
