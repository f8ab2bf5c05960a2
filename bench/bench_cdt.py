# SPDX-License-Identifier: LGPL-2.1-or-later
"""Face triangulation: the C path (core/cdt.py) against the same steps in Python.

    /usr/bin/python3 bench/bench_cdt.py            # 1e3, 1e4 and 1e5 points a face
    /usr/bin/python3 bench/bench_cdt.py --quick    # 1e3 and 1e4
    /usr/bin/python3 bench/bench_cdt.py --corpus [DIR]   # real faces (needs FreeCAD)

Both paths run steps 3-6 of FaceMesher.mesh_face on the same points: Delaunay triangulation
(the same C kernel in both), segment recovery, the flood fill, the sliver flips and, on
curved faces, the 3-D quality flips.  The Python path is tests/core/cdt_reference.py
(triangulate, Triangulation.recover, classify, remove_boundary_slivers, improve), the
version the face mesher ran before the C kernel and the tests' reference for it.

Faces, as the face mesher makes them:
  sphere  a sphere patch's (u, v) rectangle, boundary nodes at spacing h, interior nodes on a
          jittered lattice about h apart (quality flips on: the metric varies);
  plane   the same points in a plane (no quality flips, as for planes and cylinders);
  ribs    the plane with 7 internal edges across it (walls=False), their nodes 3x farther
          apart than the face's, so that every one of their segments is recovered by flips.
--corpus: every face of every solid (the first 3 of a file) of the STEP files in DIR
(default ../shared/corpus/step, or FUZZYMESH_CORPUS) at spacing diag/50: the points,
segments and walls that FaceMesher.mesh_face builds (captured at its call of
cdt.triangulate), then both paths on them without the quality flips;
totals by face size, the faces the C path refuses and why, and the Delaunay kernel's share.

Wall and CPU time (process_time), each the best of several runs (fewer for the slow Python
path at 1e5), points per CPU second, and the ratios.  "Delaunay": the CPU time of the 2-D
Delaunay kernel alone (delaunay_2d, which both paths run first) as a share of the C path's;
"after it": the CPU-time ratio of the two paths with that time taken off both, i.e. of the
steps that moved from Python to C.  The commit, the processor and the load average are
printed first: figures from a machine shared with other jobs vary from run to run.
"""
import math
import os
import subprocess
import sys
import time
import types

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)

from freecad_fuzzymesh.cad import facemesh as fmh  # noqa: E402  (imports no FreeCAD)
from freecad_fuzzymesh.core import cdt  # noqa: E402
from freecad_fuzzymesh.core.delaunay import delaunay_2d  # noqa: E402

sys.path.insert(0, os.path.join(ROOT, "tests", "core"))
import cdt_reference as ref  # noqa: E402  (the Python steps, the tests' reference)


def commit():
    try:
        return subprocess.run(["git", "describe", "--always", "--dirty"], cwd=ROOT,
                              capture_output=True, text=True).stdout.strip() or "?"
    except OSError:
        return "?"


def processor():
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
        for line in out.splitlines():
            if line.startswith("Model name:"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown processor"


def rectangle_face(n, rng, curved):
    """(u, v) in [0, 2] x [0, 1], boundary at spacing h, interior on a jittered lattice."""
    h = math.sqrt(2.0 / n)
    nu, nv = int(round(2 / h)), int(round(1 / h))
    bu, bv = np.linspace(0, 2, nu + 1)[:-1], np.linspace(0, 1, nv + 1)[:-1]
    loop = np.vstack([np.c_[bu, np.zeros(nu)], np.c_[np.full(nv, 2.0), bv],
                      np.c_[2 - bu, np.ones(nu)], np.c_[np.zeros(nv), 1 - bv]])
    g = np.stack(np.meshgrid(np.arange(h, 2 - h / 2, h), np.arange(h, 1 - h / 2, h)),
                 -1).reshape(-1, 2)
    g += (rng.random(g.shape) - 0.5) * 0.3 * h
    xy = np.vstack([loop, g])
    m = len(loop)
    segs = np.c_[np.arange(m), (np.arange(m) + 1) % m]
    if curved:
        th, ph = xy[:, 0] * 1.2, xy[:, 1] * 1.2 - 0.6
        xyz = np.c_[np.cos(ph) * np.cos(th), np.cos(ph) * np.sin(th), np.sin(ph)]
    else:
        xyz = np.c_[xy, np.zeros(len(xy))]
    return xy, segs, xyz


def ribs_face(n, rng):
    """The plane rectangle with 7 internal edges (walls=False: a rib's foot lying in the
    face) across it, their nodes 3x farther apart than the face's: every one of their
    segments crosses edges of the Delaunay triangulation."""
    xy, segs, _ = rectangle_face(n, rng, False)
    h = math.sqrt(2.0 / n)
    nb = len(segs)
    lines, inner = [], []
    d = np.array([math.cos(math.radians(35)), math.sin(math.radians(35))])
    for i in range(7):
        start = np.array([0.1 + 0.25 * i, 0.08])
        length = min(0.84 / d[1], (1.9 - start[0]) / d[0])
        k = max(2, int(length / (3 * h)))
        lines.append(start + np.linspace(0, length, k + 1)[:, None] * d)
    L = np.vstack(lines)
    interior = xy[nb:]
    dist = np.min(np.linalg.norm(interior[:, None, :] - L[None, :, :], axis=2), axis=1) \
        if len(interior) * len(L) < 5e7 else _nearest(interior, L)
    xy = np.vstack([xy[:nb], interior[dist > 0.3 * h], L])
    off = len(xy) - len(L)
    for line in lines:
        m = len(line)
        inner += [(off + j, off + j + 1) for j in range(m - 1)]
        off += m
    segs = np.vstack([segs, inner])
    walls = np.r_[np.ones(nb, bool), np.zeros(len(inner), bool)]
    return xy, segs, np.c_[xy, np.zeros(len(xy))], walls


def _nearest(q, L):
    from scipy.spatial import cKDTree
    return cKDTree(L).query(q)[0]


def python_path(xy, segs, xyz, improve, walls=None):
    """The same steps in plain Python (tests/core/cdt_reference.py, the tests' reference for
    the kernel, which the face mesher used before it), after the same Delaunay kernel."""
    tris, nbr = ref.triangulate(xy)
    tri = ref.Triangulation([tuple(q) for q in xy.tolist()], tris.tolist(), nbr.tolist())
    constrained = set()
    for a, b in segs.tolist():
        if not tri.recover(a, b):
            raise RuntimeError("segment %d-%d not recovered" % (a, b))
        constrained.add((min(a, b), max(a, b)))
    for a, b in [s for s in constrained if not tri.has_edge(*s)]:
        tri.recover(a, b)
    inner = set() if walls is None else {
        (min(a, b), max(a, b)) for (a, b), w in zip(segs.tolist(), walls) if not w}
    inside = ref.classify(tri, constrained - inner)
    ref.remove_boundary_slivers(tri, constrained, inside)
    if improve:
        ref.improve(xyz, tri, constrained, inside, np.arange(len(xy)))
    return sum(inside)


def c_path(xy, segs, xyz, improve, walls=None):
    tris, info = cdt.triangulate(xy, segs, walls=walls, xyz=xyz if improve else None,
                                 improve=improve)
    return len(tris), info


def best(fn, repeat):
    """(best wall time, best CPU time, result) of *repeat* runs."""
    t_best, c_best, out = float("inf"), float("inf"), None
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        out = fn()
        t_best = min(t_best, time.perf_counter() - t)
        c_best = min(c_best, time.process_time() - c)
    return t_best, c_best, out


def capture_corpus(folder, spacing_div=50.0, max_solids=3):
    """(name, face, xy, segments, walls) of every face mesh_face triangulates."""
    import glob
    from freecad_fuzzymesh import freecad_env
    freecad_env.ensure()
    import Part
    from freecad_fuzzymesh import Uniform
    from freecad_fuzzymesh.cad.domain import Domain
    from freecad_fuzzymesh.mesher import build_field
    out = []
    found = []
    orig = cdt.triangulate

    def triangulate_(xy, segments, walls=None, **kw):
        # the face's own call (its boundary segments and walls), the first of mesh_face
        if not found:
            found.append((np.array(xy), np.array(segments, dtype=np.int64).reshape(-1, 2),
                          None if walls is None else np.array(walls, dtype=bool)))
        return orig(xy, segments, walls=walls, **kw)

    fmh.cdt.triangulate = triangulate_
    try:
        for path in sorted(glob.glob(os.path.join(folder, "*.st*p"))):
            try:
                shape = Part.read(path)
            except Exception:       # an unreadable file is the reader's business, not ours
                continue
            h = shape.BoundBox.DiagonalLength / spacing_div
            for so in shape.Solids[:max_solids]:
                try:
                    dom = Domain(so)
                    ns = dom.sample(build_field([Uniform(spacing=h)]))
                except Exception:
                    continue
                faces = fmh.FaceMesher(dom, ns, improve=False)
                for fi in range(len(dom.faces)):
                    found.clear()
                    try:
                        faces.mesh_face(fi)
                    except Exception:
                        pass
                    if not found or not len(found[0][1]) or found[0][2] is None:
                        continue
                    xy, segs, walls = found[0]
                    out.append((os.path.basename(path), fi + 1, xy, segs, walls))
    finally:
        fmh.cdt.triangulate = orig
    return out


def corpus(folder):
    print("Corpus faces, commit %s, %s, load average %.2f at start, folder %s"
          % (commit(), processor(), os.getloadavg()[0], folder))
    faces = capture_corpus(folder)
    bins, refused, tot = {}, {}, [0, 0, 0.0, 0.0, 0.0]
    for name, fi, xy, segs, walls in faces:
        try:
            cdt.triangulate(xy, segs, walls=walls)
        except cdt.CDTInputError as exc:
            refused[exc.kind] = refused.get(exc.kind, 0) + 1
            continue
        _, c_c, _ = best(lambda: cdt.triangulate(xy, segs, walls=walls), 5)
        _, c_d, _ = best(lambda: delaunay_2d(xy), 5)
        try:
            _, c_p, _ = best(lambda: python_path(xy, segs, xyz=None, improve=False,
                                                 walls=walls), 2)
        except RuntimeError:
            refused["python failed"] = refused.get("python failed", 0) + 1
            continue
        k = int(math.log10(max(len(xy), 1)))
        for acc in (bins.setdefault(k, [0, 0, 0.0, 0.0, 0.0]), tot):
            acc[0] += 1
            acc[1] += len(xy)
            acc[2] += c_c
            acc[3] += c_p
            acc[4] += c_d
    print("%-12s %6s %8s | %8s %10s | %8s | %6s | %8s" % (
        "face points", "faces", "points", "C cpu s", "us a face", "Py cpu s", "ratio",
        "Delaunay"))
    for k in sorted(bins) + ["all"]:
        f, n, c, py, d = bins[k] if k != "all" else tot
        label = "1e%d-1e%d" % (k, k + 1) if k != "all" else "all"
        print("%-12s %6d %8d | %8.3f %10.0f | %8.3f | %5.1fx | %7.0f%%" % (
            label, f, n, c, 1e6 * c / max(f, 1), py, py / max(c, 1e-9), 100 * d / max(c, 1e-9)))
    print("refused by the C path (CDTInputError kind: faces): %s; of %d faces" % (
        refused, len(faces)))


def main():
    if "--corpus" in sys.argv:
        i = sys.argv.index("--corpus")
        folder = sys.argv[i + 1] if len(sys.argv) > i + 1 else os.environ.get(
            "FUZZYMESH_CORPUS", os.path.join(ROOT, "..", "shared", "corpus", "step"))
        return corpus(folder)
    quick = "--quick" in sys.argv
    sizes = (10 ** 3, 10 ** 4) if quick else (10 ** 3, 10 ** 4, 10 ** 5)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print("Face triangulation benchmark, commit %s, %s, %d CPUs, load average %.2f at start"
          % (commit(), processor(), os.cpu_count() or 0, load))
    cdt.triangulate(np.array([[0, 0], [1, 0], [0, 1.0]]), [[0, 1], [1, 2], [2, 0]])  # build
    print("%-7s %8s %9s | %17s %10s | %17s %10s | %13s | %8s %9s | %s" % (
        "face", "points", "triangles", "C wall/cpu (s)", "points/s", "Python wall/cpu",
        "points/s", "ratio wall/cpu", "Delaunay", "after it", "C: recovery, Delaunay, "
        "quality flips"))
    rng = np.random.default_rng(0)
    for kind in ("sphere", "plane", "ribs"):
        per_point = []
        for n in sizes:
            walls = None
            if kind == "ribs":
                xy, segs, xyz, walls = ribs_face(n, rng)
            else:
                xy, segs, xyz = rectangle_face(n, rng, kind == "sphere")
            improve = kind == "sphere"
            rep_c = 15 if n <= 10 ** 4 else 7
            rep_p = 3 if n <= 10 ** 4 else 1
            t_c, c_c, (m, info) = best(lambda: c_path(xy, segs, xyz, improve, walls), rep_c)
            _, c_d, _ = best(lambda: delaunay_2d(xy), rep_c)
            try:
                t_p, c_p, m_p = best(lambda: python_path(xy, segs, xyz, improve, walls), rep_p)
                py = "%8.4f %8.4f %10.0f" % (t_p, c_p, len(xy) / c_p)
                ratio = "%5.1fx %5.1fx" % (t_p / t_c, c_p / c_c)
                after = "%8.1fx" % ((c_p - c_d) / max(c_c - c_d, 1e-6))
                if m_p != m:
                    ratio += "*"
            except RuntimeError as exc:
                py, ratio = "%28s" % ("failed: " + str(exc))[:28], "%13s" % "-"
                after = "%9s" % "-"
            per_point.append(c_c / len(xy))
            print("%-7s %8d %9d | %8.4f %8.4f %10.0f | %s | %13s | %7.0f%% %s | %d, %d, %d" % (
                kind, len(xy), m, t_c, c_c, len(xy) / c_c, py, ratio, 100 * c_d / c_c, after,
                info["recovery_flips"], info["delaunay_flips"], info["improve_flips"]),
                flush=True)
        print("%-7s C CPU time a point, largest / smallest size: %.2f" % (
            kind, per_point[-1] / per_point[0]))
    print("(* the two paths returned different triangle counts; the C path returns the "
          "constrained Delaunay triangulation, the Python path any triangulation its flips "
          "reach)")


if __name__ == "__main__":
    main()
