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
    p.add_argument("-o", "--output", help="also write the mesh (.inp .unv .vtk .med .FCStd)")
    return p.parse_args(argv)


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
        v = mesh.volume()
        print("volume: mesh %.6g mm^3, CAD %.6g mm^3 (%+.2f %%)"
              % (v, shape.Volume, 100 * (v / shape.Volume - 1)))
    print("times: nodes %.2f s, elements %.2f s, total %.2f s" % (nodes_t, elem_t, seconds))
    if output:
        mesh.to_femmesh().write(output)
        print("wrote %s" % output)
    sys.stdout.flush()


class Timer:
    def __enter__(self):
        self.t0 = time.perf_counter()
        return self

    def __exit__(self, *exc):
        self.seconds = time.perf_counter() - self.t0
