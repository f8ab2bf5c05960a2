# SPDX-License-Identifier: LGPL-2.1-or-later
"""Mesh quality and time beside Gmsh (HXT, Delaunay) and Netgen, on the same parts.

    /usr/bin/python3 bench/bench_quality.py [--tets 400000] [--parts plate,bracket]
                                            [--benchpy /work/benchenv/bin/python]
                                            [--only ours,gmsh-hxt,gmsh-delaunay,netgen]

FreeCAD builds the parts and writes them as STEP; FuzzyMesh meshes the FreeCAD shapes
in this process; Gmsh and Netgen run in a benchmark-only virtual environment (``--benchpy``,
made with ``python3 -m venv /work/benchenv && /work/benchenv/bin/pip install gmsh
netgen-mesher numpy``) on the STEP files, each in its own process, one thread, with
their optimisers on (Gmsh: Mesh.Optimize = 1, its default; Netgen: its default
optimisation steps).  Every mesh is scored by ``core.quality.tet_summary`` so that the
figures mean the same thing for all.  Each mesher's size is calibrated by a coarse run so
that all reach about ``--tets`` tetrahedra.  Times are wall-clock seconds of the whole
volume meshing call (surface included), and of the 3-D stage alone where the mesher
reports it (for ours also the smoothing + optimisation stage, t_sm+opt), and the CPU
seconds of the meshing process (cpu), which a shared machine disturbs less than the wall
clock; read them as ratios between rows.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
WORK = os.path.join(tempfile.gettempdir(), "fm_bench_quality")


# ------------------------------------------------------------------ worker (bench venv)

def worker(args):
    """Runs in the benchmark venv: mesh a STEP file with gmsh or netgen, save nodes/tets."""
    kind, step, size, out = args.worker, args.step, args.size, args.out
    t = {}
    if kind.startswith("gmsh"):
        import gmsh
        gmsh.initialize()
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("General.NumThreads", 1)
        gmsh.option.setNumber("Mesh.MaxNumThreads1D", 1)
        gmsh.option.setNumber("Mesh.MaxNumThreads2D", 1)
        gmsh.option.setNumber("Mesh.MaxNumThreads3D", 1)
        gmsh.option.setNumber("Mesh.Algorithm3D", 10 if kind == "gmsh-hxt" else 1)
        gmsh.option.setNumber("Mesh.Optimize", 1)
        gmsh.option.setNumber("Mesh.MeshSizeMin", size)
        gmsh.option.setNumber("Mesh.MeshSizeMax", size)
        gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
        gmsh.model.occ.importShapes(step)
        gmsh.model.occ.synchronize()
        t0, c0 = time.perf_counter(), time.process_time()
        gmsh.model.mesh.generate(2)
        t1, c1 = time.perf_counter(), time.process_time()
        gmsh.model.mesh.generate(3)
        t2, c2 = time.perf_counter(), time.process_time()
        t.update(total=t2 - t0, volume=t2 - t1, cpu=c2 - c0, cpu_volume=c2 - c1)
        tags, coords, _ = gmsh.model.mesh.getNodes()
        x = np.zeros((int(tags.max()) + 1, 3))
        x[tags.astype(np.int64)] = coords.reshape(-1, 3)
        _, etags, enodes = gmsh.model.mesh.getElements(3)
        tets = np.concatenate([en for et, en in zip(gmsh.model.mesh.getElements(3)[0], enodes)
                               if et == 4]).reshape(-1, 4).astype(np.int64)
        gmsh.finalize()
    else:
        import pyngcore
        from netgen.occ import OCCGeometry
        try:
            pyngcore.SetNumThreads(1)
        except Exception:
            pass
        geo = OCCGeometry(step)
        t0, c0 = time.perf_counter(), time.process_time()
        mesh = geo.GenerateMesh(maxh=size)
        t.update(total=time.perf_counter() - t0, cpu=time.process_time() - c0)
        x = np.array([list(p.p) for p in mesh.Points()])
        x = np.vstack([np.zeros((1, 3)), x])  # 1-based point ids
        els = mesh.Elements3D().NumPy()
        tets = np.array(els["nodes"])[:, :4].astype(np.int64)
    used = np.unique(tets)
    remap = np.full(len(x), -1, np.int64)
    remap[used] = np.arange(len(used))
    np.savez(out, nodes=x[used], tets=remap[tets].astype(np.int32))
    print(json.dumps(t))


# ------------------------------------------------------------------ FreeCAD side

def freecad():
    sys.path.append("/usr/lib/freecad/lib")
    import FreeCAD
    import Part
    return FreeCAD, Part


def plate():
    FreeCAD, Part = freecad()
    return Part.makeBox(100, 40, 10).cut(Part.makeCylinder(5, 10, FreeCAD.Vector(50, 20, 0)))


def bracket():
    """L-bracket 80 x 50 with 8 mm walls, inner corner filleted (r 6), rounded outer
    corners of the base (r 8), four holes in the base and one in the upright."""
    FreeCAD, Part = freecad()
    s = Part.makeBox(80, 50, 8).fuse(Part.makeBox(8, 50, 40)).removeSplitter()
    inner = [e for e in s.Edges
             if abs(e.BoundBox.XMin - 8) < 1e-6 and abs(e.BoundBox.XMax - 8) < 1e-6
             and abs(e.BoundBox.ZMin - 8) < 1e-6 and abs(e.BoundBox.ZMax - 8) < 1e-6]
    s = s.makeFillet(6, inner)
    outer = [e for e in s.Edges
             if abs(e.BoundBox.XMin - 80) < 1e-6 and abs(e.BoundBox.XMax - 80) < 1e-6
             and e.BoundBox.ZLength > 7]
    s = s.makeFillet(8, outer)
    for x, y in ((30, 15), (30, 35), (60, 15), (60, 35)):
        s = s.cut(Part.makeCylinder(4, 8, FreeCAD.Vector(x, y, 0)))
    s = s.cut(Part.makeCylinder(5, 8, FreeCAD.Vector(0, 25, 26), FreeCAD.Vector(1, 0, 0)))
    return s.removeSplitter()


PARTS = {"plate": plate, "bracket": bracket}


def orient_and_score(x, t):
    sys.path.insert(0, ROOT)
    from freecad_fuzzymesh.core import quality
    v = quality.tet_volumes(x, t)
    if (v < 0).sum() > len(v) / 2:  # the mesher's convention is the mirror of SMESH's
        t = t[:, [0, 2, 1, 3]]
    return quality.tet_summary(x, t)


def run_ours(shape, h, smoothing):
    sys.path.insert(0, ROOT)
    import freecad_fuzzymesh as fm
    from freecad_fuzzymesh.pipeline import stage_times
    t0, c0 = time.perf_counter(), time.process_time()
    m = fm.mesh_shape(shape, [fm.Uniform(spacing=h)], kind="solid", smoothing=smoothing)
    t1, c1 = time.perf_counter(), time.process_time()
    st = m.stats
    x, t = m.nodes, m.elements
    times = stage_times(st)
    vol_stage = sum(times.get(k, 0.0) for k in ("volume_nodes", "delaunay", "smooth",
                                                  "steiner"))
    opt = st.get("optimize") or {}
    stages = {"t_" + k: round(v, 3) for k, v in times.items()}
    stages.update({"improve_" + k: v for k, v in opt.items() if k.startswith("cpu_")})
    return x, t, {"total": t1 - t0, "volume": vol_stage, "cpu": c1 - c0,
                  "smooth_opt": times.get("smooth", 0.0) + times.get("steiner", 0.0),
            "stages": stages}


def run_worker(benchpy, kind, step, size):
    out = os.path.join(WORK, "%s_%s_%.4g.npz" % (os.path.basename(step)[:-5], kind, size))
    env = dict(os.environ, OMP_NUM_THREADS="1")
    res = subprocess.run([benchpy, os.path.abspath(__file__), "--worker", kind, "--step", step,
                          "--size", repr(size), "--out", out], capture_output=True, text=True,
                         env=env)
    if res.returncode != 0:
        raise RuntimeError("%s failed:\n%s" % (kind, res.stderr[-2000:]))
    times = json.loads(res.stdout.strip().splitlines()[-1])
    d = np.load(out)
    return d["nodes"], d["tets"], times


def calibrated(run, volume, target, h_guess):
    """Run at a coarse size, then at the size that should give *target* tets, and once more
    if that run missed by more than 6 per cent (surface effects bend the size law)."""
    h = h_guess * 1.5
    x, t, times = run(h)
    for _ in range(2):
        if abs(len(t) / target - 1.0) < 0.06:
            break
        h = h * (len(t) / float(target)) ** (1.0 / 3.0)
        x, t, times = run(h)
    return h, x, t, times


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--tets", type=int, default=400000)
    ap.add_argument("--parts", default="plate,bracket")
    ap.add_argument("--only", default="ours,gmsh-hxt,gmsh-delaunay,netgen")
    ap.add_argument("--benchpy", default="/work/benchenv/bin/python")
    ap.add_argument("--smoothing", type=int, default=5)
    ap.add_argument("--worker")
    ap.add_argument("--step")
    ap.add_argument("--size", type=float)
    ap.add_argument("--out")
    args = ap.parse_args()
    if args.worker:
        return worker(args)
    os.makedirs(WORK, exist_ok=True)
    FreeCAD, Part = freecad()
    from _provenance import table
    print(table("Mesh quality and time beside Gmsh and Netgen (%d tets)" % args.tets))
    rows = []
    for name in args.parts.split(","):
        shape = PARTS[name]()
        step = os.path.join(WORK, name + ".step")
        shape.exportStep(step)
        vol = shape.Volume
        h0 = (6.5 * vol / args.tets) ** (1.0 / 3.0)
        for kind in args.only.split(","):
            if kind == "ours":
                h, x, t, times = calibrated(lambda s: run_ours(shape, s, args.smoothing),
                                            vol, args.tets, h0)
            else:
                h, x, t, times = calibrated(lambda s: run_worker(args.benchpy, kind, step, s),
                                            vol, args.tets, h0)
            s = orient_and_score(x, t)
            rows.append((name, kind, h, len(x), times, s))
            print_row(rows[-1])
            if "stages" in times:
                print("    stages (s): %s" % times["stages"])
            sys.stdout.flush()
    print()
    print(table("Mesh quality and time beside Gmsh and Netgen (%d tets)" % args.tets))
    print_table(rows)


HEAD = ("part", "mesher", "size", "nodes", "tets", "t_total", "t_3d", "t_sm+opt", "cpu",
        "min_dih", "p1_dih",
        "max_dih", "min_SICN", "mean_SICN", "min_gamma", "inverted")


def fmt(row):
    name, kind, h, nn, times, s = row
    return (name, kind, "%.3f" % h, "%d" % nn, "%d" % s["elements"], "%.2f" % times["total"],
            "%.2f" % times["volume"] if "volume" in times else "-",
            "%.2f" % times["smooth_opt"] if "smooth_opt" in times else "-",
            "%.2f" % times["cpu"] if "cpu" in times else "-",
            "%.1f" % s["min_dihedral_deg"], "%.1f" % s["p1_dihedral_deg"],
            "%.1f" % s["max_dihedral_deg"], "%.3f" % s["min_sicn"], "%.3f" % s["mean_sicn"],
            "%.3f" % s["min_gamma"], "%d" % s["inverted"])


def print_row(row):
    print("  ".join("%s=%s" % kv for kv in zip(HEAD, fmt(row))))


def print_table(rows):
    cells = [HEAD] + [fmt(r) for r in rows]
    w = [max(len(c[i]) for c in cells) for i in range(len(HEAD))]
    for k, c in enumerate(cells):
        print(" | ".join(v.rjust(w[i]) for i, v in enumerate(c)))
        if k == 0:
            print("-|-".join("-" * x for x in w))


if __name__ == "__main__":
    main()
