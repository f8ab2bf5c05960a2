# SPDX-License-Identifier: LGPL-2.1-or-later
"""Mean element edge length against the requested size: ours at node spacing h, Gmsh at
mesh size h.

    /usr/bin/python3 bench/bench_edge_length.py [--sizes 4,2.5,1.6] [--parts plate,bracket]
                                               [--only ours,gmsh-hxt,gmsh-delaunay]
                                               [--benchpy /work/benchenv/bin/python]

"Spacing" in FuzzyMesh is node spacing (the distance between neighbouring nodes); Gmsh's
mesh size is a target edge length.  For each part and size this meshes with
``mesh_shape(shape, [Uniform(h)])`` (tetra4, default smoothing and optimisation) and with
Gmsh (MeshSizeMin = MeshSizeMax = h, its optimiser on; in the benchmark-only venv, as
``bench_quality.py`` runs it), and prints the mean, median and 10th / 90th percentiles of the
unique edge lengths over h, and the median nearest-neighbour node distance over h.
"""
import argparse
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import bench_quality as bq  # noqa: E402
from _provenance import table  # noqa: E402

EDGES = np.array([[0, 1], [1, 2], [0, 2], [0, 3], [1, 3], [2, 3]])


def edge_figures(x, t, h):
    e = np.unique(np.sort(t[:, EDGES].reshape(-1, 2), axis=1), axis=0)
    L = np.linalg.norm(x[e[:, 0]] - x[e[:, 1]], axis=1) / h
    from scipy.spatial import cKDTree
    used = np.unique(t)
    d, _ = cKDTree(x[used]).query(x[used], k=2)
    return {"mean": float(L.mean()), "median": float(np.median(L)),
            "p10": float(np.percentile(L, 10)), "p90": float(np.percentile(L, 90)),
            "nn": float(np.median(d[:, 1]) / h), "nodes": len(used), "tets": len(t)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="4,2.5,1.6")
    ap.add_argument("--parts", default="plate,bracket")
    ap.add_argument("--only", default="ours,gmsh-hxt,gmsh-delaunay")
    ap.add_argument("--benchpy", default="/work/benchenv/bin/python")
    args = ap.parse_args()
    os.makedirs(bq.WORK, exist_ok=True)
    bq.freecad()
    print(table("Mean edge length / h (ours: node spacing h; Gmsh: mesh size h)"))
    print("%-8s %-14s %6s %8s %8s %10s %8s %8s %8s %8s" % (
        "part", "mesher", "h", "nodes", "tets", "mean e/h", "median", "p10", "p90", "NN/h"))
    for name in args.parts.split(","):
        shape = bq.PARTS[name]()
        step = os.path.join(bq.WORK, name + ".step")
        shape.exportStep(step)
        for h in (float(v) for v in args.sizes.split(",")):
            for kind in args.only.split(","):
                if kind == "ours":
                    x, t, _ = bq.run_ours(shape, h, 5)
                else:
                    x, t, _ = bq.run_worker(args.benchpy, kind, step, h)
                f = edge_figures(np.asarray(x, float), np.asarray(t, np.int64), h)
                print("%-8s %-14s %6.2f %8d %8d %10.3f %8.3f %8.3f %8.3f %8.3f" % (
                    name, kind, h, f["nodes"], f["tets"], f["mean"], f["median"], f["p10"],
                    f["p90"], f["nn"]), flush=True)


if __name__ == "__main__":
    main()
