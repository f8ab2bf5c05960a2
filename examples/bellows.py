# SPDX-License-Identifier: LGPL-2.1-or-later
"""The paper's Fig. 14: a symmetric bellows with two convolutions, meshed all-quad.

The profile (radius against axial position) is a straight cuff, two smooth convolutions
and a straight cuff; revolving it about the z axis gives one face of revolution (a seam
where the revolution closes).  The shell is meshed with quadrilaterals only by the paper's
conversion (section 3.6).  Run it with FreeCAD's Python:

    /usr/bin/python3 examples/bellows.py [spacing_mm (2.9)] [order (1)]
"""
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def bellows_shape(inner=40.0, depth=12.0, pitch=24.0, cuff=15.0, convolutions=2, angle=360.0):
    """A face of revolution: cuff, *convolutions* waves of *depth* and *pitch*, cuff (mm)."""
    from freecad_fuzzymesh import freecad_env
    FreeCAD = freecad_env.ensure()
    import Part
    pts = []
    length = convolutions * pitch
    n = 24 * convolutions
    pts.append(FreeCAD.Vector(inner, 0, 0))
    for k in range(n + 1):
        z = cuff + length * k / n
        # symmetric wave: r = inner at both ends of each convolution, inner + depth mid-way
        r = inner + depth * 0.5 * (1 - math.cos(2 * math.pi * (z - cuff) / pitch))
        pts.append(FreeCAD.Vector(r, 0, z))
    pts.append(FreeCAD.Vector(inner, 0, 2 * cuff + length))
    wire = Part.Wire([Part.LineSegment(pts[0], pts[1]).toShape(),
                      _spline(pts[1:-1]).toShape(),
                      Part.LineSegment(pts[-2], pts[-1]).toShape()])
    return wire.revolve(FreeCAD.Vector(0, 0, 0), FreeCAD.Vector(0, 0, 1), angle)


def _spline(points):
    import Part
    c = Part.BSplineCurve()
    c.interpolate(points)
    return c


PAPER = {"nodes": 3588, "elements": 3870}   # Fig. 14


def main(spacing=2.9, order=1):
    import freecad_fuzzymesh as fm
    from freecad_fuzzymesh.core import quads
    shape = bellows_shape()
    mesh = fm.mesh_shape(shape, [fm.Uniform(spacing=spacing)], kind="shell", quads=True,
                         order=order, smoothing=5)
    rep = quads.quad_report(mesh.nodes, mesh.corner_elements())
    print("bellows: %d faces, area %.0f mm^2, spacing %g mm"
          % (len(shape.Faces), shape.Area, spacing))
    print("nodes %d, elements %d (%s); the paper's Fig. 14: %d nodes, %d elements"
          % (len(mesh.nodes), len(mesh.elements), mesh.element_type, PAPER["nodes"],
             PAPER["elements"]))
    print("quad angles %.1f .. %.1f deg, scaled Jacobian min %.2f, >= 0.3 for %.1f %% of quads"
          % (rep["min_angle_deg"], rep["max_angle_deg"], rep["min_scaled_jacobian"],
             100 * rep["frac_sj_ge_0.3"]))
    return mesh


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 2.9,
         int(sys.argv[2]) if len(sys.argv) > 2 else 1)
