# SPDX-License-Identifier: LGPL-2.1-or-later
"""The geometry's feature-size pattern: how fast its field answers, how long measuring costs.

    /usr/bin/python3 bench/bench_sizefield.py              # field evaluation rates
    /usr/bin/python3 bench/bench_sizefield.py --corpus [DIR] [--files a.step,b.step]

Field rates (``core.sizefield.SourceField``, C tree): 10 000 sources, 2 million points,
CPU time of this process (the machine is shared), for sources on a shell (a part's surface)
and spread through a box, points in random order and in lattice order (as the mesher asks:
face lattices, bucket samples), with and without a cap (the user's spacing, as the
superposition passes it), exact and at the mesher's 2 % tolerance.

Corpus: for every solid, the time of ``cad.features.feature_sources`` (a fresh copy of the
solid, nothing triangulated before) beside that of ``mesh_shape`` at h = diag / 25 without
the pattern, in the same process, and the source count; a total line.
"""
import argparse
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)


def processor():
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown"


def rates(n_points=2_000_000, k=10_000):
    from freecad_fuzzymesh.core import sizefield as sf
    rng = np.random.default_rng(1)
    X = rng.normal(size=(k, 3))
    shell = 50.0 * X / np.linalg.norm(X, axis=1)[:, None]
    sets = {"shell": sf.Sources(shell, rng.uniform(0.5, 2.0, k), rng.uniform(0, 1.0, k)),
            "box": sf.Sources(rng.uniform(-50, 50, (k, 3)), rng.uniform(0.5, 2.0, k),
                              rng.uniform(0, 1.0, k))}
    P = rng.uniform(-50, 50, (n_points, 3))
    m = int(round(n_points ** (1 / 3.0)))
    g = np.linspace(-50, 50, m)
    L = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    print("field evaluation, %d sources, CPU time, processor %s" % (k, processor()))
    for name, src in sets.items():
        for tol in (0.0, 0.02):
            f = sf.SourceField(src, ratio=1.5, tolerance=tol)
            f.spacing(P[:10])
            for order, Q in (("random", P), ("lattice", L)):
                for cap in (None, 4.0):
                    c = None if cap is None else np.full(len(Q), cap)
                    t = time.process_time()
                    f.spacing(Q, cap=c)
                    dt = time.process_time() - t
                    print("  %-5s tolerance %-4g %-7s %-8s %6.2f M points/s"
                          % (name, tol, order, "cap %g" % cap if cap else "no cap",
                             len(Q) / dt / 1e6))


def corpus(folder, files=None):
    from freecad_fuzzymesh import freecad_env
    freecad_env.ensure()
    import Part
    import freecad_fuzzymesh as fm
    from freecad_fuzzymesh.cad import features
    names = sorted(f for f in os.listdir(folder) if f.lower().endswith((".step", ".stp")))
    if files:
        names = [f for f in names if f in set(files.split(","))]
    features.feature_sources(Part.makeBox(1, 1, 1))          # imports, kernels built
    print("feature measurement beside meshing at diag/25 without it (CPU s), processor %s"
          % processor())
    tf = tm = 0.0
    n = 0
    for name in names:
        shape = Part.Shape()
        shape.read(os.path.join(folder, name))
        for i, solid in enumerate(shape.Solids):
            st = {}
            t = time.process_time()
            src = features.feature_sources(solid.copy(), stats=st)
            dt_f = time.process_time() - t
            t = time.process_time()
            try:
                fm.mesh_shape(solid.copy(), [fm.Uniform(solid.BoundBox.DiagonalLength / 25)],
                              feature_size=False)
                dt_m = time.process_time() - t
            except fm.FuzzyMeshError:            # a solid that does not mesh: no ratio
                dt_m = float("nan")
            print("  %-34s s%-2d features %6.3f s (%6d sources)  meshing %6.2f s"
                  % (name[:34], i + 1, dt_f, len(src), dt_m))
            if np.isfinite(dt_m):
                tf += dt_f
                tm += dt_m
                n += 1
    print("total over %d solids that mesh: features %.2f s, meshing at diag/25 %.2f s (%.0f %%)"
          % (n, tf, tm, 100 * tf / max(tm, 1e-9)))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--corpus", nargs="?", const=os.path.join(ROOT, "..", "shared", "corpus",
                                                             "step"))
    ap.add_argument("--files")
    args = ap.parse_args()
    if args.corpus:
        corpus(os.path.abspath(args.corpus), args.files)
    else:
        rates()


if __name__ == "__main__":
    main()
