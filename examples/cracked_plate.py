# SPDX-License-Identifier: LGPL-2.1-or-later
"""The paper's Fig. 13: a plate with two dissimilar surface cracks, meshed with tetrahedra.

Two semi-elliptical surface cracks of different size and shape break the top face of a
plate.  Each crack is modelled as a thin semi-elliptical slot (its faces GAP = 1 mm apart),
so the solid is an ordinary closed BRep; the crack front is the slot's elliptical edge.  The
node patterns: a uniform base; one CrackTip pattern along each crack front (a rosette of
rings in the front's normal planes, paper Fig. 3(b)), graded out to the base spacing; and a
Region round each slot with a spacing about the gap, so that the two faces of a crack are
never joined by one element (the centroid test of mis-match removal cannot see an element
that spans a gap much narrower than itself; the paper's Fig. 8(b) asks for the same denser
nodes near such boundaries).  The script counts the elements that bridge a crack: none.

    /usr/bin/python3 examples/cracked_plate.py            # full size (paper: 16,252 nodes)
    /usr/bin/python3 examples/cracked_plate.py --reduced  # a coarse mesh, seconds
"""
from _report import Timer, arguments, freecad, render, report

# as printed under Fig. 13: the same counts as under Fig. 12, most likely a copy of them
PAPER = {"figure": "Fig. 13", "nodes": 16252, "elements": 9059}
LENGTH, WIDTH, THICK = 120.0, 60.0, 20.0                    # mm
GAP = 1.0                                                   # crack opening (slot width), mm
# (x of the crack plane, y of its centre, half-length c on the surface, depth a)
CRACKS = ((40.0, 30.0, 12.0, 7.0), (80.0, 24.0, 6.0, 5.0))


def crack_slot(x0, y0, c, a):
    """A semi-elliptical slot solid in the plane x = x0 (thickness GAP along x), opening on
    the top face z = THICK: the crack of half-length c and depth a."""
    FreeCAD = freecad()
    import Part
    V = FreeCAD.Vector
    major, minor = (c, a) if c >= a else (a, c)
    e = Part.Ellipse(V(0, 0, 0), major, minor)
    face = Part.Face(Part.Wire([e.toShape()]))
    if c < a:
        face.rotate(V(0, 0, 0), V(0, 0, 1), 90)
    # ellipse in the xy plane, y axis up -> the crack plane: local x -> global y, local y -> z
    face.rotate(V(0, 0, 0), V(1, 0, 0), 90)      # xy -> xz
    face.rotate(V(0, 0, 0), V(0, 0, 1), 90)      # xz -> yz
    face.translate(V(x0 - 0.5 * GAP, y0, THICK))
    return face.extrude(V(GAP, 0, 0))


def cracked_plate():
    """The plate with its two slots, and the crack-front edges (one elliptical edge each)."""
    freecad()
    import Part
    plate = Part.makeBox(LENGTH, WIDTH, THICK)
    for crack in CRACKS:
        plate = plate.cut(crack_slot(*crack))
    plate = plate.Solids[0]
    fronts = []
    for x0, y0, c, a in CRACKS:
        # the front: the curved edge of the slot on its face x = x0 - GAP/2
        cands = [e for e in plate.Edges if not hasattr(e.Curve, "Direction")
                 and abs(e.BoundBox.XMin - (x0 - 0.5 * GAP)) < 1e-6
                 and abs(e.BoundBox.XMax - (x0 - 0.5 * GAP)) < 1e-6]
        assert len(cands) == 1, "crack at x = %g: %d front edges" % (x0, len(cands))
        fronts.append(cands[0])
    return plate, fronts


def bridging_elements(mesh):
    """Elements that join the two faces of a crack (nodes on both sides of a slot, centroid
    within the crack's semi-ellipse): a mesh that keeps the cracks open has none."""
    import numpy as np
    p = mesh.nodes[mesh.corner_elements()]
    lo, hi, mid = p[:, :, 0].min(axis=1), p[:, :, 0].max(axis=1), p.mean(axis=1)
    count = 0
    for x0, y0, c, a in CRACKS:
        across = (lo < x0 - 0.25 * GAP) & (hi > x0 + 0.25 * GAP)
        inside = ((mid[:, 1] - y0) / c) ** 2 + ((mid[:, 2] - THICK) / a) ** 2 < 1.0
        count += int((across & inside).sum())
    return count


def main(argv=None):
    args = arguments(__doc__.splitlines()[0], argv)
    import freecad_fuzzymesh as fm
    spacing, tip, near = (8.0, 0.6, 1.0) if args.reduced else (5.0, 0.4, 0.9)
    order = args.order or (1 if args.reduced else 2)
    shape, fronts = cracked_plate()
    patterns = [fm.Uniform(spacing=spacing)]
    patterns += [fm.CrackTip(f, spacing=tip, extent=6.0) for f in fronts]
    FreeCAD = freecad()
    for x0, y0, c, a in CRACKS:
        zone = FreeCAD.BoundBox(x0 - GAP, y0 - c - GAP, THICK - a - GAP, x0 + GAP, y0 + c + GAP,
                                THICK + 1.0)
        patterns.append(fm.Region(zone, spacing=near, transition=4.0))
    with Timer() as t:
        mesh = fm.mesh_shape(shape, patterns, kind="solid", order=order, smoothing=5)
    report("plate with two surface cracks: %d faces, cracks %s mm (c x a), base spacing %g mm,"
           " crack fronts %g mm" % (len(shape.Faces), ", ".join("%gx%g" % (c, a) for _, _, c, a
                                                                in CRACKS), spacing, tip),
           mesh, t.seconds, PAPER, args.output, shape)
    print("elements bridging a crack: %d" % bridging_elements(mesh))
    if args.png:
        render(mesh, args.png, "%s: %d nodes, %d elements" % (PAPER["figure"], len(mesh.nodes),
                                                               len(mesh.elements)))
    return mesh


if __name__ == "__main__":
    main()
