# SPDX-License-Identifier: LGPL-2.1-or-later
"""Bulk geometry evaluation (cad.geomeval) against FreeCAD's per-point calls.

    /usr/bin/python3 bench/bench_geomeval.py [CORPUS_DIR] [--points N] [--faces K]

For each surface type of the STEP corpus (and of generated shapes for the types the
corpus lacks) and each edge curve type: points per second of SurfaceEval / CurveEval
(points, first derivatives, normals, inversion of surface points, projection of points off
the surface) and of FreeCAD's face.valueAt, face.derivative1At, Surface.parameter (edges:
edge.valueAt, edge.derivative1At, Curve.parameter), and the build cost per face or edge.
Figures are per point, the best of three runs over up to K entities of the type, in wall
time and in CPU time of this process (the machine may be shared); FreeCAD's calls are timed
on a smaller sample.  The corpus folder: the argument, else $FUZZYMESH_CORPUS, else
../shared/corpus/step beside the repository.  Figures are printed, never asserted.
"""
import argparse
import collections
import glob
import math
import os
import subprocess
import sys
import time

import numpy as np

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
sys.path.insert(0, ROOT)

from freecad_fuzzymesh import freecad_env   # noqa: E402

freecad_env.ensure()
import FreeCAD   # noqa: E402
import Part      # noqa: E402

from freecad_fuzzymesh.cad.geomeval import CurveEval, SurfaceEval   # noqa: E402

V = FreeCAD.Vector


def commit():
    try:
        return subprocess.run(["git", "describe", "--always", "--dirty"], cwd=ROOT,
                              capture_output=True, text=True).stdout.strip() or "unknown"
    except OSError:
        return "unknown"


def processor():
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
        for line in out.splitlines():
            if line.startswith("Model name:"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown processor"


def corpus_faces_edges(folder):
    faces, edges = collections.defaultdict(list), collections.defaultdict(list)
    if folder:
        for fn in sorted(glob.glob(os.path.join(folder, "*.step"))):
            for solid in Part.read(fn).Solids:
                for f in solid.Faces:
                    faces[type(f.Surface).__name__].append(f)
                for e in solid.Edges:
                    if not e.Degenerated:
                        edges[type(e.Curve).__name__].append(e)
    return faces, edges


def generated_faces():
    """Faces of the types a machined-parts corpus rarely has."""
    out = collections.defaultdict(list)
    shapes = [Part.makeSphere(5), Part.makeTorus(10, 2), Part.makeCone(1, 3, 4)]
    c = Part.BSplineCurve()
    c.interpolate([V(2, 0, 0), V(3, 0, 2), V(2.5, 0, 4), V(1, 0, 6)])
    wire = Part.Wire([c.toShape(), Part.makeLine(V(1, 0, 6), V(0, 0, 6)),
                      Part.makeLine(V(0, 0, 6), V(0, 0, 0)), Part.makeLine(V(0, 0, 0), V(2, 0, 0))])
    shapes.append(Part.Face(wire).revolve(V(0, 0, 0), V(0, 0, 1), 360))
    shapes.append(Part.makeSphere(4).cut(Part.makeBox(10, 10, 10)).makeOffsetShape(0.5, 1e-5))
    for s in shapes:
        for f in s.Faces:
            out[type(f.Surface).__name__].append(f)
    return out


def best_of(fn, repeat=3):
    wall = cpu = math.inf
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        fn()
        wall = min(wall, time.perf_counter() - t)
        cpu = min(cpu, time.process_time() - c)
    return wall, cpu


def rate(fn, npts, repeat=3):
    wall, cpu = best_of(fn, repeat)
    return wall / npts * 1e6, cpu / npts * 1e6


def _uv(face, n, rng):
    u0, u1, v0, v1 = face.ParameterRange
    return np.column_stack([rng.uniform(u0, u1, n), rng.uniform(v0, v1, n)])


def bench_surfaces(faces, n, kmax, rng):
    print("\nsurfaces: microseconds a point, wall / CPU (ours: %d points a face; FreeCAD: %d;"
          " projections of off-surface points: a quarter of those)"
          % (n, max(20, n // 50)))
    head = ("type", "faces", "build", "points", "deriv", "normal", "invert", "project",
            "FC value", "FC deriv", "FC param", "speed-up")
    print("  %-19s %5s %11s %11s %11s %11s %11s %11s %11s %11s %11s %8s" % head)
    for kind in sorted(faces, key=lambda k: -len(faces[k])):
        fl = faces[kind][:kmax]
        build = rate(lambda: [SurfaceEval.of_face(f) for f in fl], len(fl), 1)
        ses = [SurfaceEval.of_face(f) for f in fl]
        UVs = [_uv(f, n, rng) for f in fl]
        Ps = [se.points(UV) for se, UV in zip(ses, UVs)]
        off = [P + 1e-3 * se.size * se.normals(UV) for se, UV, P in zip(ses, UVs, Ps)]
        for se, P in zip(ses, Ps):
            se.parameters(P[:10])          # the seed grid, built once per face
        tot = n * len(fl)
        r_p = rate(lambda: [se.points(UV) for se, UV in zip(ses, UVs)], tot)
        r_d = rate(lambda: [se.derivatives(UV) for se, UV in zip(ses, UVs)], tot)
        r_n = rate(lambda: [se.normals(UV) for se, UV in zip(ses, UVs)], tot)
        r_i = rate(lambda: [se.parameters(P) for se, P in zip(ses, Ps)], tot)
        r_j = rate(lambda: [se.project(X) for se, X in zip(ses, off)], tot)
        m = max(20, n // 50)
        small = [UV[:m].tolist() for UV in UVs]
        r_fv = rate(lambda: [[f.valueAt(a, b) for a, b in uv] for f, uv in zip(fl, small)],
                    m * len(fl), 1)
        r_fd = rate(lambda: [[f.derivative1At(a, b) for a, b in uv] for f, uv in zip(fl, small)],
                    m * len(fl), 1)
        mp = max(5, m // 4)
        surfs = [f.Surface for f in fl]
        offs = [[V(*x) for x in X[:mp].tolist()] for X in off]
        r_fp = rate(lambda: [[s.parameter(x) for x in xs] for s, xs in zip(surfs, offs)],
                    mp * len(fl), 1)

        def fmt(r):
            return "%5.2f/%-5.2f" % r if r[0] < 100 else "%5.0f/%-5.0f" % r
        print("  %-19s %5d %11s %11s %11s %11s %11s %11s %11s %11s %11s %7.0fx"
              % (kind, len(fl), "%.0f/%.0f" % build, fmt(r_p), fmt(r_d), fmt(r_n), fmt(r_i),
                 fmt(r_j), fmt(r_fv), fmt(r_fd), fmt(r_fp), r_fv[1] / r_p[1]))


def bench_curves(edges, n, kmax):
    print("\nedge curves: microseconds a point, wall / CPU")
    head = ("type", "edges", "build", "points", "deriv", "invert", "length", "FC value",
            "FC deriv", "FC param", "speed-up")
    print("  %-14s %5s %11s %11s %11s %11s %11s %11s %11s %11s %8s" % head)
    for kind in sorted(edges, key=lambda k: -len(edges[k])):
        el = edges[kind][:kmax]
        build = rate(lambda: [CurveEval.of_edge(e) for e in el], len(el), 1)
        ces = [CurveEval.of_edge(e) for e in el]
        ts = [np.linspace(ce.range[0], ce.range[1], n) for ce in ces]
        Ps = [ce.points(t) for ce, t in zip(ces, ts)]
        for ce, P in zip(ces, Ps):
            ce.parameters(P[:5])
        tot = n * len(el)
        r_p = rate(lambda: [ce.points(t) for ce, t in zip(ces, ts)], tot)
        r_d = rate(lambda: [ce.derivative(t) for ce, t in zip(ces, ts)], tot)
        r_i = rate(lambda: [ce.parameters(P) for ce, P in zip(ces, Ps)], tot)
        fresh = [CurveEval.of_edge(e) for e in el]
        r_l = rate(lambda: [c.length for c in fresh], len(el), 1)
        m = max(20, n // 50)
        small = [t[:m].tolist() for t in ts]
        r_fv = rate(lambda: [[e.valueAt(x) for x in t] for e, t in zip(el, small)], m * len(el), 1)
        r_fd = rate(lambda: [[e.derivative1At(x) for x in t] for e, t in zip(el, small)],
                    m * len(el), 1)
        curves = [e.Curve for e in el]
        pts = [[V(*x) for x in P[:m].tolist()] for P in Ps]
        r_fp = rate(lambda: [[c.parameter(x) for x in xs] for c, xs in zip(curves, pts)],
                    m * len(el), 1)

        def fmt(r):
            return "%5.2f/%-5.2f" % r if r[0] < 100 else "%5.0f/%-5.0f" % r
        print("  %-14s %5d %11s %11s %11s %11s %11s %11s %11s %11s %7.0fx"
              % (kind, len(el), "%.0f/%.0f" % build, fmt(r_p), fmt(r_d), fmt(r_i),
                 "%.0f/%.0f" % r_l, fmt(r_fv), fmt(r_fd), fmt(r_fp), r_fv[1] / r_p[1]))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("corpus", nargs="?", default=None)
    ap.add_argument("--points", type=int, default=20000, help="points a face / an edge")
    ap.add_argument("--faces", type=int, default=30, help="entities a type at most")
    args = ap.parse_args()
    folder = args.corpus or os.environ.get("FUZZYMESH_CORPUS") or \
        os.path.join(os.path.dirname(os.path.abspath(ROOT)), "shared", "corpus", "step")
    if not glob.glob(os.path.join(folder, "*.step")):
        print("no STEP corpus at %s: generated shapes only" % folder)
        folder = None
    print("bulk geometry evaluation, commit %s, %s, %d CPUs, load average %.2f"
          % (commit(), processor(), os.cpu_count() or 0, os.getloadavg()[0]))
    print("FreeCAD %s" % ".".join(FreeCAD.Version()[:3]))
    rng = np.random.default_rng(0)
    faces, edges = corpus_faces_edges(folder)
    if folder:
        print("corpus %s: %d faces, %d edges" % (folder, sum(map(len, faces.values())),
                                                 sum(map(len, edges.values()))))
    for kind, fl in generated_faces().items():
        if kind not in faces:
            faces[kind + " (gen)"] = fl
    bench_surfaces(faces, args.points, args.faces, rng)
    bench_curves(edges, args.points // 4, args.faces)
    print("\nbuild and length: microseconds an entity, wall / CPU; speed-up: FreeCAD's valueAt"
          " against our points, CPU time a point")


if __name__ == "__main__":
    main()
