# SPDX-License-Identifier: LGPL-2.1-or-later
"""Shared by the examples: FreeCAD set-up, the command line (--reduced) and the printed
figures (nodes, elements, quality, times) that tests/e2e/test_examples.py reads."""
import argparse
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)


def freecad():
    from freecad_fuzzymesh import freecad_env
    return freecad_env.ensure()


def arguments(description, argv=None):
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--reduced", action="store_true",
                   help="a coarse mesh of the same model, for the test suite (seconds)")
    p.add_argument("--order", type=int, choices=(1, 2), default=None,
                   help="element order (default: 2 at full size, 1 reduced)")
    p.add_argument("-o", "--output", help="also write the mesh (.inp .unv .vtk .med .z88)")
    p.add_argument("--png", help="also render the surface of the mesh to this PNG file")
    return p.parse_args(argv)


def cad_volume(shape):
    """The volume of *shape*: OCC's mass properties, except for shapes with B-spline faces,
    where they are not reliable (3.6 % high on a lofted part with OCCT 7.6, 11.7 % off on
    the blade's loft with OCCT 7.8): there the fine triangulation of reference_volume."""
    import Part
    if not any(isinstance(f.Surface, Part.BSplineSurface) for f in shape.Faces):
        return shape.Volume
    return reference_volume(shape)[0]


def report(title, mesh, seconds, paper=None, output=None, shape=None):
    """Print the figures of *mesh* in the fixed format the example test parses."""
    st = mesh.stats
    q = mesh.quality()
    nodes_t = st.get("t_surface_nodes", st.get("t_nodes", 0.0)) + st.get("t_volume_nodes", 0.0)
    elem_t = st.get("t_delaunay", 0.0) + st.get("t_mismatch", 0.0)
    print(title)
    print("nodes %d, elements %d (%s)" % (len(mesh.nodes), len(mesh.elements),
                                          mesh.element_type))
    if paper:
        print("the paper's %s: %d nodes, %d elements" % (paper["figure"], paper["nodes"],
                                                       paper["elements"]))
    if mesh.is_solid:
        print("quality: min dihedral %.1f deg, min SICN %.3f, mean SICN %.3f, inverted %d"
              % (q["min_dihedral_deg"], q["min_sicn"], q["mean_sicn"], q["inverted"]))
    else:
        print("quality: min angle %.1f deg, min SICN %.3f, inverted %d"
              % (q.get("min_angle_deg", float("nan")), q.get("min_sicn", float("nan")),
                 q.get("inverted", 0)))
    if mesh.is_solid and "nodes_kind" in st:
        inner, outer = split_quality(mesh)
        print("quality inside: min dihedral %.1f deg, min SICN %.3f (elements with a node off "
              "the boundary); on the boundary: min dihedral %.1f deg, min SICN %.3f (%d "
              "elements with all four nodes on it)" % (inner + outer))
    if shape is not None and mesh.is_solid:
        v = mesh.volume()
        ref, ref_err = reference_volume(shape)
        gap, gap_abs = chord_gap(mesh, shape)
        print("volume: mesh %.6g mm^3, CAD %.6g mm^3 (%+.3f %%), chordal gap %+.3f %% "
              "(of segments %.3f %%, reference within %.3f %%)"
              % (v, ref, 100 * (v / ref - 1), 100 * gap / ref, 100 * gap_abs / ref,
                 100 * ref_err / ref))
    print("times: nodes %.2f s, elements %.2f s, total %.2f s" % (nodes_t, elem_t, seconds))
    if output:
        mesh.to_femmesh().write(output)
        print("wrote %s" % output)
    sys.stdout.flush()


def split_quality(mesh):
    """((min dihedral, min SICN) of the elements with a node off the boundary, which the
    optimiser can move, and (min dihedral, min SICN, count) of those with all four nodes on
    the boundary, which keep the shape the surface mesh gives them)."""
    import numpy as np
    from freecad_fuzzymesh.core import quality as cq
    T = mesh.corner_elements()
    dih = cq.tet_dihedral_angles(mesh.nodes, T).min(axis=1)
    sicn = cq.tet_sicn(mesh.nodes, T)
    on = (np.asarray(mesh.stats["nodes_kind"])[T] != 3).all(axis=1)   # 3: a volume node
    inner = (float(dih[~on].min()), float(sicn[~on].min())) if (~on).any() else (90.0, 1.0)
    outer = ((float(dih[on].min()), float(sicn[on].min()), int(on.sum())) if on.any()
             else (90.0, 1.0, 0))
    return inner, outer


def reference_volume(shape):
    """The CAD volume from a fine triangulation of the shape (divergence theorem), and an
    estimate of its error: the change from a triangulation twice as coarse (the chordal
    deficit falls at least in proportion to the tolerance).  OpenCASCADE's ``Shape.Volume``
    is not accurate for every face type: for the lofted B-spline blade it is 3 % above what
    its triangulations converge to."""
    import numpy as np

    def volume(tol):       # on a copy without triangulation: OCC keeps a finer one
        pts, tris = shape.cleaned().tessellate(tol)
        V = np.array([(p.x, p.y, p.z) for p in pts])
        T = np.array(tris, dtype=np.int64)
        a, b, c = V[T[:, 0]], V[T[:, 1]], V[T[:, 2]]
        return abs(float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum()) / 6.0)
    tol = 2e-4 * shape.BoundBox.DiagonalLength
    fine = volume(tol)
    return fine, abs(fine - volume(2.0 * tol))


def chord_gap(mesh, shape):
    """The volume between the boundary triangles of *mesh* and the CAD faces, signed (> 0
    where a triangle lies outside the solid, as across a concave face), for a mesh whose
    boundary nodes lie on the faces: what its volume should differ from the CAD volume by.

    The face deviates from a triangle's plane by a function that vanishes at its three
    nodes; where that is quadratic (the face smooth at the scale of the triangle) its
    integral over the triangle is 3/4 of the triangle's area times its value at the
    centroid.  The deviation is measured by projecting the centroid onto the triangle's CAD
    face, its sign by the triangle's outward normal.  Returns (gap, sum of |terms|)."""
    import numpy as np
    import FreeCAD
    B = mesh.boundary[:, :3]
    P = mesh.nodes
    G = P[B].mean(axis=1)
    n = np.cross(P[B[:, 1]] - P[B[:, 0]], P[B[:, 2]] - P[B[:, 0]])
    area = 0.5 * np.linalg.norm(n, axis=1)
    n /= np.maximum(2.0 * area, 1e-300)[:, None]
    d = np.zeros(len(B))
    ids = mesh.boundary_face_ids
    for fi in np.unique(ids):
        surf = shape.Faces[int(fi)].Surface
        if type(surf).__name__ == "Plane":
            continue
        for k in np.flatnonzero(ids == fi):
            u, v = surf.parameter(FreeCAD.Vector(*G[k]))
            q = surf.value(u, v)
            d[k] = float(np.dot(G[k] - (q.x, q.y, q.z), n[k]))
    terms = 0.75 * area * d
    return float(terms.sum()), float(np.abs(terms).sum())


def render(mesh, path, title, elev=25, azim=-60, size=(7, 5.5)):
    """Render the surface of *mesh* (boundary faces of a solid, or the shell elements) to a
    PNG with matplotlib: flat faces lit from the viewer's upper left, element edges drawn."""
    import numpy as np
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection
    if mesh.is_solid:
        faces = mesh.boundary[:, :3]
    else:
        faces = mesh.corner_elements()
    poly = mesh.nodes[faces]
    if poly.shape[1] == 4:      # a quad need not be flat: the normal of its diagonals
        n = np.cross(poly[:, 2] - poly[:, 0], poly[:, 3] - poly[:, 1])
    else:
        n = np.cross(poly[:, 1] - poly[:, 0], poly[:, 2] - poly[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    e, a = np.radians(elev), np.radians(azim)
    eye = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
    light = eye + np.array([0.0, 0.0, 0.6])
    light /= np.linalg.norm(light)
    # back faces off (outward normals): matplotlib sorts polygons by depth only roughly, and
    # the faces turned away from the viewer are what shows through where it gets it wrong
    front = n @ eye > 0
    if front.sum() < 0.2 * len(front):          # inward-oriented shell: the other side
        front = ~front
    poly, n = poly[front], n[front]
    shade = 0.35 + 0.65 * np.abs(n @ light)
    colours = np.column_stack([0.55 * shade, 0.68 * shade, 0.85 * shade, np.ones(len(shade))])
    fig = plt.figure(figsize=size)
    ax = fig.add_subplot(111, projection="3d")
    ax.set_proj_type("ortho")
    ax.add_collection3d(Poly3DCollection(poly, facecolors=colours, edgecolors=(0, 0, 0, 0.45),
                                         linewidths=0.15))
    lo, hi = mesh.nodes.min(axis=0), mesh.nodes.max(axis=0)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(np.maximum(hi - lo, 1e-3 * (hi - lo).max()), zoom=1.0)
    ax.view_init(elev, azim)
    ax.set_axis_off()
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    print("rendered %s" % path)


class Timer:
    def __enter__(self):
        self.t0 = time.perf_counter()
        return self

    def __exit__(self, *exc):
        self.seconds = time.perf_counter() - self.t0
