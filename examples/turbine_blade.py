# SPDX-License-Identifier: LGPL-2.1-or-later
"""The paper's Fig. 12: part of a turbine blade, a solid bounded by free-form faces.

The airfoil is a smooth cambered teardrop section interpolated by a periodic B-spline; four
sections, each smaller and twisted further than the one below, are lofted into a solid
whose side is B-spline surfaces (OpenCASCADE splits the loft into four faces at the knots
of the section curves), closed by planar root and tip faces.  A uniform base pattern, and a Region pattern of half
the spacing over the root, where a blade carries its largest bending stress, graded back
to the base spacing above it.

    /usr/bin/python3 examples/turbine_blade.py            # full size (paper: 16,252 nodes)
    /usr/bin/python3 examples/turbine_blade.py --reduced  # a coarse mesh, seconds
"""
import math

from _report import Timer, arguments, cad_volume, freecad, render, report

PAPER = {"figure": "Fig. 12", "nodes": 16252, "elements": 9059}
CHORD, THICKNESS, CAMBER, SPAN = 60.0, 0.13, 0.08, 90.0       # mm, fractions of the chord
SECTIONS = ((0.0, 1.00, 0.0), (30.0, 0.92, 12.0), (60.0, 0.84, 24.0), (90.0, 0.78, 34.0))


def section_points(scale, twist_deg, z, n=20):
    """Closed airfoil outline (n points, first != last) at height z, chord * scale, twisted
    by twist_deg about the z axis.

    A smooth teardrop: x = c/2 cos(t), half-thickness T c sin(t) (1 + 0.2 cos(t)) (thick
    at the leading edge x = +c/2, thin and round at the trailing edge), bent on a parabolic
    camber line; smooth everywhere, so the B-spline through it has no curvature spikes."""
    FreeCAD = freecad()
    c = CHORD * scale
    a = math.radians(twist_deg)
    pts = []
    for k in range(n):
        t = 2 * math.pi * k / n
        x = 0.5 * math.cos(t)
        y = THICKNESS * math.sin(t) * (1 + 0.2 * math.cos(t)) + CAMBER * (1 - 4 * x * x)
        X, Y = x * c, y * c
        pts.append(FreeCAD.Vector(X * math.cos(a) - Y * math.sin(a),
                                  X * math.sin(a) + Y * math.cos(a), z))
    return pts


def blade():
    freecad()
    import Part
    wires = []
    for z, scale, twist in SECTIONS:
        c = Part.BSplineCurve()
        c.interpolate(section_points(scale, twist, z), PeriodicFlag=True)
        wires.append(Part.Wire([c.toShape()]))
    solid = Part.makeLoft(wires, True, False)
    if solid.Volume < 0:
        solid.reverse()
    return solid.Solids[0] if solid.ShapeType != "Solid" else solid


def main(argv=None):
    args = arguments(__doc__.splitlines()[0], argv)
    import freecad_fuzzymesh as fm
    spacing = 6.0 if args.reduced else 3.8
    order = args.order or (1 if args.reduced else 2)
    shape = blade()
    FreeCAD = freecad()
    bb = shape.BoundBox
    root = FreeCAD.BoundBox(bb.XMin - 1, bb.YMin - 1, bb.ZMin - 1, bb.XMax + 1, bb.YMax + 1,
                            bb.ZMin + 0.15 * SPAN)
    patterns = [fm.Uniform(spacing=spacing),
                fm.Region(root, spacing=0.5 * spacing, transition=3 * spacing)]
    with Timer() as t:
        mesh = fm.mesh_shape(shape, patterns, kind="solid", order=order, smoothing=5)
    kinds = sorted({type(f.Surface).__name__ for f in shape.Faces})
    report("turbine blade: %d faces (%s), volume %.0f mm^3, spacing %g mm"
           % (len(shape.Faces), ", ".join(kinds), cad_volume(shape), spacing),
           mesh, t.seconds, PAPER, args.output, shape)
    if args.png:
        render(mesh, args.png, "%s: %d nodes, %d elements" % (PAPER["figure"], len(mesh.nodes),
                                                               len(mesh.elements)))
    return mesh


if __name__ == "__main__":
    main()
