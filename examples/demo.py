# SPDX-License-Identifier: LGPL-2.1-or-later
"""`make demo`: mesh the bundled plate with a hole, solve it with CalculiX, save the document.

The plate (100 x 40 x 10 mm, hole 10 mm) is read from examples/data/plate_with_hole.step,
meshed by FuzzyMesh with a uniform base pattern and a Hole pattern at the rim, pulled with
10 kN on its right end while the left end is fixed, and solved by CalculiX through the FEM
workbench's ccxtools.  Prints nodes, elements, quality figures, times and the maximum von
Mises stress; saves out/plate_with_hole.FCStd.
"""
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from freecad_fuzzymesh import freecad_env  # noqa: E402

FreeCAD = freecad_env.ensure()
import Part  # noqa: E402

import freecad_fuzzymesh as fm  # noqa: E402
from freecad_fuzzymesh.fem import analysis as an  # noqa: E402


def main():
    out_dir = os.path.join(ROOT, "out")
    os.makedirs(out_dir, exist_ok=True)
    doc = FreeCAD.newDocument("PlateWithHole")
    part = doc.addObject("Part::Feature", "Plate")
    part.Shape = Part.read(os.path.join(ROOT, "examples", "data", "plate_with_hole.step"))
    doc.recompute()
    shape = part.Shape
    rim = [e for e in shape.Edges if hasattr(e.Curve, "Radius")][0]
    patterns = [fm.Uniform(spacing=4.0), fm.Hole(rim, spacing=1.0, extent=12.0)]
    t = time.perf_counter()
    mesh_obj = fm.make_mesh(doc, part, patterns, order=2)
    doc.recompute()
    t_mesh = time.perf_counter() - t
    if not mesh_obj.Status.startswith("ok"):
        print("meshing failed:", mesh_obj.Status)
        return 1
    mesh = mesh_obj.Proxy.mesh   # the arrays of the mesh just stored in the object
    q = mesh.quality()
    fixed = an.faces_where(shape, lambda c: abs(c.x) < 1e-6)
    loaded = an.faces_where(shape, lambda c: abs(c.x - 100.0) < 1e-6)
    analysis = an.static_analysis(doc, part, mesh_obj, fixed=fixed, force="10 kN",
                                  force_faces=loaded, force_direction_edge=None)
    force = doc.getObject("ConstraintForce")
    force.Direction = (part, [_edge_along_x(shape)])
    doc.recompute()
    t = time.perf_counter()
    result = an.run_ccx(analysis)
    t_ccx = time.perf_counter() - t
    path = os.path.join(out_dir, "plate_with_hole.FCStd")
    doc.saveAs(path)
    net = 10000.0 / ((40.0 - 10.0) * 10.0)
    print("FuzzyMesh demo: plate with a hole, tension 10 kN")
    print("  nodes            %d" % mesh_obj.FemMesh.NodeCount)
    print("  elements         %d %s" % (len(mesh.elements), mesh.element_type))
    print("  min dihedral     %.1f deg   (1st percentile %.1f deg)"
          % (q["min_dihedral_deg"], q["p1_dihedral_deg"]))
    print("  min SICN         %.3f       (mean %.3f)" % (q["min_sicn"], q["mean_sicn"]))
    print("  inverted         %d" % q["inverted"])
    print("  Jacobian ratio   %.3f min   (%d mid-side nodes left on the straight chord)"
          % (q["min_jacobian_ratio"], q["straightened_midnodes"]))
    print("  meshing time     %.2f s (document object, incl. FemMesh)" % t_mesh)
    print("  CalculiX time    %.2f s" % t_ccx)
    print("  max displacement %.5f mm" % an.max_displacement(result))
    print("  max von Mises    %.1f MPa  (net-section stress %.1f MPa, ratio %.2f)"
          % (an.max_von_mises(result), net, an.max_von_mises(result) / net))
    print("  saved            %s" % path)
    return 0


def _edge_along_x(shape):
    for i, e in enumerate(shape.Edges):
        if isinstance(e.Curve, Part.Line):
            d = e.Vertexes[-1].Point - e.Vertexes[0].Point
            if abs(d.y) < 1e-9 and abs(d.z) < 1e-9 and abs(d.x) > 0:
                return "Edge%d" % (i + 1)
    raise RuntimeError("no straight edge along x")


if __name__ == "__main__":
    sys.exit(main())
