# SPDX-License-Identifier: LGPL-2.1-or-later
"""The paper's Fig. 11: half of a piston head, a solid meshed with tetrahedra.

A crown over a skirt, a ring groove, pin bosses with the pin bore,
cut in half through the pin axis (the symmetry plane y = 0).  Two node patterns, as in the
paper: the uniform base pattern over the whole part, and a stress-concentration pattern
(Corner) at four corners of the symmetry section, the two re-entrant corners where the
crown meets the skirt inside and the two roots of the ring groove.

    /usr/bin/python3 examples/piston_head.py            # full size (paper: 27,458 nodes)
    /usr/bin/python3 examples/piston_head.py --reduced  # a coarse mesh, seconds
"""
from _report import Timer, arguments, freecad, render, report

PAPER = {"figure": "Fig. 11", "nodes": 27458, "elements": 14250}
R, R_IN, HEIGHT, CROWN = 50.0, 44.0, 55.0, 15.0            # mm
GROOVE_Z, GROOVE_H, GROOVE_D = 46.0, 2.5, 3.0
PIN_Z, BOSS_R, PIN_R = 22.0, 9.0, 5.0


def piston_half():
    """The half piston head as a Part solid (y >= 0), built from primitives."""
    FreeCAD = freecad()
    import Part
    V = FreeCAD.Vector
    body = Part.makeCylinder(R, HEIGHT).cut(Part.makeCylinder(R_IN, HEIGHT - CROWN))
    groove = Part.makeCylinder(R + 1, GROOVE_H, V(0, 0, GROOVE_Z)).cut(
        Part.makeCylinder(R - GROOVE_D, GROOVE_H, V(0, 0, GROOVE_Z)))
    body = body.cut(groove)
    boss = Part.makeCylinder(BOSS_R, 2 * R_IN, V(-R_IN, 0, PIN_Z), V(1, 0, 0)).common(
        Part.makeCylinder(R_IN + 0.5, HEIGHT))
    body = body.fuse(boss).removeSplitter()
    body = body.cut(Part.makeCylinder(PIN_R, 2 * R + 2, V(-R - 1, 0, PIN_Z), V(1, 0, 0)))
    half = body.common(Part.makeBox(2 * R + 10, R + 10, HEIGHT + 10, V(-R - 5, 0, -5)))
    return half.removeSplitter().Solids[0]


def four_corners(shape):
    """The vertices of the four stress-concentration corners on the symmetry plane."""
    want = [(R_IN, HEIGHT - CROWN), (R - GROOVE_D, GROOVE_Z)]
    out = []
    for v in shape.Vertexes:
        p = v.Point
        for r, z in want:
            if abs(abs(p.x) - r) < 1e-6 and abs(p.y) < 1e-6 and abs(p.z - z) < 1e-6:
                out.append(v)
    assert len(out) == 4, "expected four corners, found %d" % len(out)
    return out


def main(argv=None):
    args = arguments(__doc__.splitlines()[0], argv)
    import freecad_fuzzymesh as fm
    spacing, corner = (6.0, 2.4) if args.reduced else (3.8, 0.9)
    order = args.order or (1 if args.reduced else 2)
    shape = piston_half()
    patterns = [fm.Uniform(spacing=spacing)]
    patterns += [fm.Corner(v, spacing=corner, extent=4 * spacing) for v in four_corners(shape)]
    with Timer() as t:
        mesh = fm.mesh_shape(shape, patterns, kind="solid", order=order, smoothing=5)
    report("half piston head: %d faces, volume %.0f mm^3, base spacing %g mm, four corners "
           "at %g mm" % (len(shape.Faces), shape.Volume, spacing, corner),
           mesh, t.seconds, PAPER, args.output, shape)
    if args.png:
        render(mesh, args.png, "%s: %d nodes, %d elements" % (PAPER["figure"], len(mesh.nodes),
                                                               len(mesh.elements)),
               elev=18, azim=-70)
    return mesh


if __name__ == "__main__":
    main()
