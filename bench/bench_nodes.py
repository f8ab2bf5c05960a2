# SPDX-License-Identifier: LGPL-2.1-or-later
"""Benchmark of the bucketing node generation (paper, section 3.3) and of the whole solid
pipeline against the node count (the paper's Fig. 15).

    /usr/bin/python3 bench/bench_nodes.py                 # node generation only
    /usr/bin/python3 bench/bench_nodes.py --pipeline      # + total meshing time, Fig. 15

Node generation: volume nodes of a plate with a hole (100 x 40 x 10, hole radius 5) for a
uniform field and for a field graded toward the hole, from 1e4 to 1e6 nodes; the surface
triangulation's vertices are the fixed nodes.  Prints accepted volume nodes a second and
time(1e6) / time(1e5), and the median of nearest-neighbour distance / h.
Pipeline: freecad_fuzzymesh.mesh_shape on the same plate (FreeCAD), total time from
Mesh.stats, drawn into docs/img/fig15_time_vs_nodes.png (data beside it, .csv; redraw with
--replot docs/img/fig15_time_vs_nodes.csv).
"""
import argparse
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
sys.path.insert(0, HERE)
from _provenance import table  # noqa: E402

from freecad_fuzzymesh.core import nodes  # noqa: E402
from freecad_fuzzymesh.core.density import SpacingField  # noqa: E402
from freecad_fuzzymesh.core.patterns import UniformCore  # noqa: E402
from freecad_fuzzymesh.pipeline import stage_times  # noqa: E402

A, B, H, R = 100.0, 40.0, 10.0, 5.0     # plate with a hole through its centre


def plate_surface(hs):
    """Closed triangulation of the plate with a hole, edges about hs long."""
    n = max(16, int(np.ceil(2 * np.pi * R / hs)))
    n += (-n) % 8
    nz = max(1, int(np.ceil(H / hs)))
    ang = 2 * np.pi * np.arange(n) / n
    c, s = np.cos(ang), np.sin(ang)
    circ = np.column_stack([R * c, R * s])
    # rays from the centre to the rectangle [-A/2, A/2] x [-B/2, B/2]
    t = np.minimum(np.where(c != 0, (A / 2) / np.maximum(np.abs(c), 1e-300), np.inf),
                   np.where(s != 0, (B / 2) / np.maximum(np.abs(s), 1e-300), np.inf))
    rect = np.column_stack([c, s]) * t[:, None]
    # top/bottom: nr strips between circle and rectangle along the rays
    nr = max(1, int(np.ceil((t.max() - R) / hs)))
    V, T = [], []
    rings = [circ + (rect - circ) * (k / nr) for k in range(nr + 1)]
    idx = {}

    def vid(key, p):
        if key not in idx:
            idx[key] = len(V)
            V.append(p)
        return idx[key]

    for z, zi, flip in ((0.0, 0, False), (H, nz, True)):
        for k in range(nr):
            for i in range(n):
                j = (i + 1) % n
                a = vid(("r", k, i, zi), (*rings[k][i], z))
                b = vid(("r", k + 1, i, zi), (*rings[k + 1][i], z))
                cc = vid(("r", k + 1, j, zi), (*rings[k + 1][j], z))
                d = vid(("r", k, j, zi), (*rings[k][j], z))
                T += [(a, b, cc), (a, cc, d)] if not flip else [(a, cc, b), (a, d, cc)]
    for ring in (0, nr):
        for zk in range(nz):
            for i in range(n):
                j = (i + 1) % n
                z0, z1 = H * zk / nz, H * (zk + 1) / nz
                key = lambda ii, zz: ("r", ring, ii, zz) if zz in (0, nz) else ("w", ring, ii, zz)
                p = rings[ring]
                a = vid(key(i, zk), (*p[i], z0))
                b = vid(key(j, zk), (*p[j], z0))
                cc = vid(key(j, zk + 1), (*p[j], z1))
                d = vid(key(i, zk + 1), (*p[i], z1))
                T += [(a, b, cc), (a, cc, d)]
    return np.array(V, float), np.array(T)


class HoleField:
    """h = h0 at the hole's wall, growing by g per unit distance, at most hmax."""

    def __init__(self, h0, g, hmax):
        self.h0, self.g, self.hmax = h0, g, hmax

    def spacing(self, P):
        P = np.asarray(P)
        d = np.abs(np.hypot(P[:, 0], P[:, 1]) - R)
        return np.minimum(self.h0 + self.g * d, self.hmax)

    def min_spacing(self):
        return self.h0

    def max_spacing(self):
        return self.hmax


def nn_median(P, fixed, field):
    from scipy.spatial import cKDTree
    sub = P[:: max(1, len(P) // 200000)]
    d, _ = cKDTree(np.vstack([fixed, P])).query(sub, k=2)
    return float(np.median(d[:, 1] / field.spacing(sub)))


def timed(fn, repeat):
    """Best wall time and best process (CPU) time of *repeat* calls, and the last result.
    fill_volume runs on one thread, so its CPU time is what it costs on an idle core; the
    wall time also counts waiting for a core on a shared machine."""
    wall, cpu = np.inf, np.inf
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        out = fn()
        cpu = min(cpu, time.process_time() - c)
        wall = min(wall, time.perf_counter() - t)
    return wall, cpu, out


VOLUME = A * B * H - np.pi * R ** 2 * H


def make_case(kind, target):
    """Field, surface and fixed nodes for about *target* volume nodes."""
    scale = (nodes.DENSITY * VOLUME / target) ** (1 / 3.0)
    for _ in range(3):
        if kind == "uniform":
            field = SpacingField([UniformCore(scale)])
        else:
            # 4x finer at the hole's wall, reaching the coarse spacing 4 radii away
            field = HoleField(0.25 * scale, 0.75 * scale / (4 * R), scale)
        V, T = plate_surface(field.min_spacing() * 2.0)
        # surface nodes follow the field, as the pipeline's face nodes do
        fixed = V[nodes.accept(V, field.spacing(V), ratio=nodes.RATIO)]
        n = len(nodes.fill_volume(V, T, field, fixed))
        if abs(n / target - 1) < 0.03:
            break
        scale *= (n / target) ** (1 / 3.0)
    return field, V, T, fixed


def node_generation(targets, repeat):
    print(table("Node generation"))
    print("Node generation (fill_volume), plate %gx%gx%g with a hole r=%g; "
          "best of %d" % (A, B, H, R, repeat))
    print("%-8s %8s %9s %9s %9s %11s %11s %7s" % ("field", "target", "nodes", "wall s", "cpu s",
                                                  "nodes/s", "nodes/cpu-s", "NN/h"))
    rows = {}
    for kind in ("uniform", "graded"):
        rows[kind] = []
        for target in targets:
            field, V, T, fixed = make_case(kind, target)
            wall, cpu, P = timed(lambda: nodes.fill_volume(V, T, field, fixed), repeat)
            med = nn_median(P, fixed, field)
            rows[kind].append((target, len(P), wall, cpu))
            print("%-8s %8.0e %9d %9.3f %9.3f %11.3e %11.3e %7.3f"
                  % (kind, target, len(P), wall, cpu, len(P) / wall, len(P) / cpu, med))
            sys.stdout.flush()
    for kind, rr in rows.items():
        t = {r[0]: r for r in rr}
        if 1e5 in t and 1e6 in t:
            print("%s: time(1e6)/time(1e5) = %.2f wall, %.2f cpu  (nodes %d / %d)"
                  % (kind, t[1e6][2] / t[1e5][2], t[1e6][3] / t[1e5][3], t[1e6][1], t[1e5][1]))
    return rows


def pipeline(targets, out_png):
    sys.path.append("/usr/lib/freecad/lib")
    try:
        import FreeCAD
        import Part
        import freecad_fuzzymesh as fm
    except ImportError as exc:
        print("pipeline: FreeCAD not importable (%s); skipped" % exc)
        return None
    plate = Part.makeBox(A, B, H).cut(Part.makeCylinder(R, H, FreeCAD.Vector(A / 2, B / 2, 0)))
    print(table("Total meshing time (mesh_shape, kind='solid', Uniform), plate with a hole"))
    print("%9s %10s %10s %s" % ("target", "nodes", "total s", "stages"))
    rows = []
    for target in targets:
        h = (nodes.DENSITY * VOLUME / target) ** (1 / 3.0)
        t = time.perf_counter()
        mesh = fm.mesh_shape(plate, [fm.Uniform(spacing=h)], kind="solid", order=1, smoothing=2)
        wall = time.perf_counter() - t
        st = getattr(mesh, "stats", {}) or {}
        total = float(st.get("t_total", wall))
        stages = " ".join("%s=%.2f" % kv for kv in stage_times(st).items() if kv[0] != "total")
        rows.append((len(mesh.nodes), total, float(st.get("t_volume_nodes", 0.0)),
                     float(st.get("t_surface_nodes", 0.0))))
        print("%9.0e %10d %10.2f %s" % (target, len(mesh.nodes), total, stages))
        sys.stdout.flush()
    with open(os.path.splitext(out_png)[0] + ".csv", "w") as fh:
        fh.write("nodes,total_s,volume_nodes_s,surface_nodes_s\n")
        for r in rows:
            fh.write("%d,%.3f,%.3f,%.3f\n" % r)
    plot_fig15(rows, out_png)
    return rows


def plot_fig15(rows, out_png):
    """Total meshing time and node generation time against the node count (paper Fig. 15)."""
    n = np.array([r[0] for r in rows], float)
    t = np.array([r[1] for r in rows], float)
    if len(rows) >= 2:
        i5, i6 = np.argmin(abs(np.log(n / 1e5))), np.argmin(abs(np.log(n / 1e6)))
        if i6 != i5:
            print("pipeline: time(%d nodes)/time(%d nodes) = %.2f" % (n[i6], n[i5], t[i6] / t[i5]))
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(5.8, 4.3))
    ax.plot(n, t, "o-", color="k", label="total meshing time")
    ax.plot(n, [r[2] + r[3] for r in rows], "s--", color="0.45",
            label="node generation (surface + volume)")
    ax.set_xlabel("total number of nodes")
    ax.set_ylabel("processing time (s)")
    ax.set_title("Processing time vs. number of nodes\n(plate with a hole; cf. paper Fig. 15)",
                 fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", fontsize=9)
    fig.tight_layout()
    os.makedirs(os.path.dirname(out_png), exist_ok=True)
    fig.savefig(out_png, dpi=120)
    plt.close(fig)
    print("wrote", out_png)


def replot(csv, out_png):
    rows = [tuple(float(x) for x in line.split(","))
            for line in open(csv).read().splitlines()[1:] if line.strip()]
    plot_fig15(rows, out_png)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--max-nodes", type=float, default=1e6)
    ap.add_argument("--pipeline", action="store_true", help="also time mesh_shape (FreeCAD)")
    ap.add_argument("--no-nodes", action="store_true", help="skip the node generation part")
    ap.add_argument("--replot", metavar="CSV", help="redraw Fig. 15 from a saved CSV and stop")
    ap.add_argument("--repeat", type=int, default=3, help="runs per size (best is kept)")
    ap.add_argument("--png", default=os.path.join(os.path.dirname(HERE), "docs", "img",
                                                  "fig15_time_vs_nodes.png"))
    a = ap.parse_args()
    if a.replot:
        replot(a.replot, a.png)
        return
    targets = [x for x in (1e4, 3e4, 1e5, 3e5, 1e6) if x <= a.max_nodes]
    if not a.no_nodes:
        node_generation(targets, a.repeat)
    if a.pipeline:
        pipeline(targets, a.png)


if __name__ == "__main__":
    main()
