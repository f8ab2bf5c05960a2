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
    the blade's loft with OCCT 7.8) and the volume of a fine tessellation is used."""
    import math
    import numpy as np
    import Part
    if not any(isinstance(f.Surface, Part.BSplineSurface) for f in shape.Faces):
        return shape.Volume
    pts, tris = shape.tessellate(1e-4 * shape.BoundBox.DiagonalLength)
    p = np.array([tuple(v) for v in pts])[np.array(tris, dtype=np.int64)]
    return abs(math.fsum(np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])))) / 6.0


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
    if shape is not None and mesh.is_solid:
        v, cad = mesh.volume(), cad_volume(shape)
        print("volume: mesh %.6g mm^3, CAD %.6g mm^3 (%+.2f %%)" % (v, cad, 100 * (v / cad - 1)))
    print("times: nodes %.2f s, elements %.2f s, total %.2f s" % (nodes_t, elem_t, seconds))
    if output:
        mesh.to_femmesh().write(output)
        print("wrote %s" % output)
    sys.stdout.flush()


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
