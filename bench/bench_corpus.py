# SPDX-License-Identifier: LGPL-2.1-or-later
"""Every solid of every STEP file of a corpus, meshed at four settings, beside Gmsh HXT.

    /usr/bin/python3 bench/bench_corpus.py [DIR] [--files a.step,b.step] [--settings 12,25,50,25q]
                                           [--gmsh-factor F] [--benchpy /work/benchenv/bin/python]
                                           [--no-gmsh] [--json out.json] [--timeout 900]
                                           [--feature-size on|off|key=value,...]
                                           [--same-as earlier.json]

DIR defaults to $FUZZYMESH_CORPUS, else ../shared/corpus/step beside the repository.  A
setting "N" meshes each solid at spacing h = diag / N (diag: the solid's bounding-box
diagonal), order 1; "Nq" at the same spacing, order 2 (tetra10).  Defaults: 12, 25, 50, 25q.

One row per solid and setting: conforming (the mesh's boundary is exactly its surface mesh),
closed (every boundary edge in exactly two boundary triangles), inverted elements, the
volume error against the CAD volume (against a fine tessellation where OCC's ``Shape.Volume``
disagrees with it by more than 0.2 %, marked ``T``), the smallest and the 1st-percentile
dihedral angle, nodes, elements and the wall time of ``mesh_shape``; where it raised, the
error.  The solid's smallest CAD wedge (the interior angle of two faces at a convex edge)
is printed where it is under 10 degrees: a mesh cannot have a dihedral angle larger than
the geometry's own there.  So is the smallest corner of a face (two edges of one face
meeting at a vertex, ``corner``): a cusp of a face, such as a step of a face that runs out
to nothing at a vertex, where elements next to it are as thin as the step; it is named, not
counted as the geometry's limit.  Where a corner is under 1 degree (a cusp), the row also
gives the 1st percentile of the elements farther than h from the cusp's vertex, and how
many are within.

With Gmsh importable from the benchmark-only environment (``--benchpy``), each solid is
also meshed by Gmsh HXT (Mesh.Algorithm3D = 10), one thread, optimiser on, at mesh size
``F * h`` (``--gmsh-factor``, one factor for the whole corpus so that the total element
counts match: FuzzyMesh's spacing is node spacing, Gmsh's size is edge length).  Gmsh's
time is that of generate(2) + generate(3), ours that of ``mesh_shape`` (both without the
file reading).  Every mesh is scored by ``core.quality.tet_summary``.

Each row carries a digest of its mesh (md5 of the node coordinates and the elements, as
float64 and int32 bytes).  ``--same-as earlier.json`` (a ``--json`` file of another run,
another commit) says after the summary on how many solids the two runs made the same mesh,
and names the others: a change meant to leave the meshes as they were is checked by that
line, and its timings then compare like with like.

Each STEP file is meshed in its own process (a time-out or a crash is a row, not the end of
the run); the summary line per setting counts solids, conforming and closed ones, volume
within 1 %, min dihedral >= 5 and 1st percentile >= 25 degrees, and the time ratio to Gmsh
(total and median per solid).
"""
import argparse
import hashlib
import json
import math
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
WORK = os.path.join(tempfile.gettempdir(), "fm_bench_corpus")
DEFAULT_SETTINGS = "12,25,50,25q"


def default_corpus():
    env = os.environ.get("FUZZYMESH_CORPUS")
    if env:
        return env
    for cand in (os.path.join(ROOT, "..", "shared", "corpus", "step"),
                 "/work/shared/corpus/step"):
        if os.path.isdir(cand):
            return os.path.abspath(cand)
    return None


def parse_setting(s):
    order = 2 if s.endswith("q") else 1
    return float(s.rstrip("q")), order


def git_describe():
    try:
        return subprocess.check_output(["git", "-C", ROOT, "describe", "--always", "--dirty"],
                                       text=True, stderr=subprocess.DEVNULL).strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def processor():
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown"


# ------------------------------------------------------------------ geometry figures

def tessellated_volume(shape, deflection):
    pts, tris = shape.tessellate(deflection)
    P = np.array([[p.x, p.y, p.z] for p in pts])
    T = np.asarray(tris, np.int64).reshape(-1, 3)
    if not len(T):
        return float("nan")
    a, b, c = P[T[:, 0]], P[T[:, 1]], P[T[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def smallest_wedge(solid, samples=5):
    """Smallest interior angle (degrees) of two faces of *solid* at a convex edge."""
    import Part  # noqa: F401
    owners = {}
    for face in solid.Faces:
        for e in face.Edges:
            owners.setdefault(e.hashCode(), []).append((face, e))
    best = 180.0
    for pairs in owners.values():
        if len(pairs) != 2:
            continue
        (f1, e1), (f2, _) = pairs
        if e1.Degenerated or e1.Length <= 0:
            continue
        for t in np.linspace(e1.FirstParameter, e1.LastParameter, samples + 2)[1:-1]:
            p = e1.valueAt(float(t))
            tang = e1.tangentAt(float(t))
            if e1.Orientation == "Reversed":
                tang = -tang
            try:
                n1 = f1.normalAt(*f1.Surface.parameter(p))
                n2 = f2.normalAt(*f2.Surface.parameter(p))
            except Exception:   # a point the surface cannot invert: skip the sample
                continue
            a = math.degrees(n1.getAngle(n2))
            inward = n1.cross(tang)            # into face 1, perpendicular to the edge
            if inward.Length == 0:
                continue
            convex = inward.dot(n2) < 0
            if convex:
                best = min(best, 180.0 - a)
    return best


CUSP_DEG = 1.0     # a face corner under this is a cusp


def smallest_corner(solid, cusps=None):
    """Smallest angle (degrees) between two edges of one face of *solid* where they meet at
    a vertex (a cusp of the face where it is near 0), from the edges' tangents there.  With
    a list *cusps*, the points of the vertices where a corner is under ``CUSP_DEG`` are
    appended to it."""
    best = 180.0
    for face in solid.Faces:
        ends, seen = {}, set()
        for e in face.Edges:
            if e.Degenerated or e.Length <= 0 or e.hashCode() in seen:
                continue    # a seam is listed twice, once each way: one end direction each
            seen.add(e.hashCode())
            for par, sign in ((e.FirstParameter, 1.0), (e.LastParameter, -1.0)):
                p = e.valueAt(par)      # the vertex at this end (Vertexes is not in order)
                vx = min(e.Vertexes, key=lambda v: (v.Point - p).Length)
                try:
                    t = e.tangentAt(par) * sign     # pointing away from the vertex
                except Exception:   # no tangent there (a singular point): skip that end
                    continue
                if t.Length > 0:
                    ends.setdefault(vx.hashCode(), []).append(t)
        for key, ts in ends.items():
            for i in range(len(ts)):
                for j in range(i + 1, len(ts)):
                    a = math.degrees(ts[i].getAngle(ts[j]))
                    best = min(best, a)
                    if a < CUSP_DEG and cusps is not None:
                        cusps.append(key)
    if cusps is not None:
        pts = {v.hashCode(): tuple(v.Point) for v in solid.Vertexes}
        cusps[:] = [pts[k] for k in dict.fromkeys(cusps) if k in pts]
    return best


def p1_away(nodes, tets, points, radius):
    """(1st-percentile worst dihedral angle of the elements whose centroid is farther than
    *radius* from every one of *points*, how many are nearer), or None without points."""
    from freecad_fuzzymesh.core import quality
    if not points:
        return None
    c = nodes[tets[:, :4]].mean(axis=1)
    P = np.asarray(points, dtype=np.float64)
    near = np.zeros(len(c), bool)
    for p in P:
        near |= np.linalg.norm(c - p, axis=1) <= radius
    if near.all():
        return None
    dmin = quality.tet_dihedral_angles(nodes, tets[~near]).min(axis=1)
    return float(np.percentile(dmin, 1)), int(near.sum())


# ------------------------------------------------------------------ our worker (FreeCAD)

def closed_manifold(tris):
    e = np.sort(np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]]), axis=1)
    _, cnt = np.unique(e, axis=0, return_counts=True)
    return bool(len(tris)) and bool((cnt == 2).all())


def boundary_of(tets):
    from freecad_fuzzymesh.core.mesh import TET_FACES
    f = tets[:, TET_FACES].reshape(-1, 3)
    key = np.sort(f, axis=1)
    _, inv, cnt = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    return f[cnt[inv.ravel()] == 1]


def mesh_digest(nodes, elements):
    """md5 of a mesh's node coordinates (float64) and elements (int32), in their order."""
    h = hashlib.md5(np.ascontiguousarray(nodes, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(elements, dtype=np.int32).tobytes())
    return h.hexdigest()


def same_meshes(rows, earlier):
    """The line of --same-as: on how many solids (and settings) both runs have a mesh with
    the same digest, and which differ or are missing from either."""
    def key(r):
        return (r["file"], r["solid"], r["setting"])
    old = {key(r): r.get("digest") for r in earlier}
    same, differ = 0, []
    for r in rows:
        d = r.get("digest")
        if d is None and old.get(key(r)) is None:
            continue              # no mesh in either run (an error row in both)
        if d is not None and d == old.get(key(r)):
            same += 1
        else:
            differ.append("%s s%d %s" % key(r))
    line = "same meshes as the earlier run: %d of %d" % (same, same + len(differ))
    if differ:
        line += "; different or missing: " + ", ".join(differ[:20]) + (
            " and %d more" % (len(differ) - 20) if len(differ) > 20 else "")
    return line


def feature_size(fm, spec):
    """The mesh_shape feature_size argument of --feature-size: on, off, or key=value,..."""
    if spec in (None, "", "on"):
        return True
    if spec == "off":
        return False
    kw = {}
    for item in spec.split(","):
        k, v = item.split("=")
        kw[k] = v.lower() == "true" if v.lower() in ("true", "false") else float(v)
    return fm.FeatureSize(**kw)


def ours_worker(args):
    sys.path.insert(0, ROOT)
    from freecad_fuzzymesh import freecad_env
    freecad_env.ensure()
    import FreeCAD  # noqa: F401
    import Part
    import freecad_fuzzymesh as fm
    from freecad_fuzzymesh.core import quality
    from freecad_fuzzymesh.pipeline import stage_times
    shape = Part.Shape()
    shape.read(args.step)
    settings = [parse_setting(s) for s in args.settings.split(",")]
    # one small mesh first: module imports and kernel loading are not the part's time (Gmsh's
    # is measured without its start-up either)
    fm.mesh_shape(Part.makeBox(1, 1, 1), [fm.Uniform(spacing=0.3)], kind="solid", order=2)
    base = os.path.splitext(os.path.basename(args.step))[0]
    for si, solid in enumerate(shape.Solids):
        diag = solid.BoundBox.DiagonalLength
        cad_vol = solid.Volume
        tess_vol = tessellated_volume(solid, 1e-4 * diag)
        use_tess = abs(cad_vol - tess_vol) > 2e-3 * abs(tess_vol)
        ref_vol = tess_vol if use_tess else cad_vol
        wedge = smallest_wedge(solid)
        cusps = []
        corner = smallest_corner(solid, cusps)
        brep = os.path.join(WORK, "%s_solid%d.brep" % (base, si + 1))
        solid.exportBrep(brep)
        for div, order in settings:
            h = diag / div
            row = {"file": os.path.basename(args.step), "solid": si + 1,
                   "faces": len(solid.Faces), "setting": "%g%s" % (div, "q" if order == 2 else ""),
                   "h": h, "order": order, "brep": brep, "ref_volume": ref_vol,
                   "volume_ref": "T" if use_tess else "C", "wedge_deg": wedge,
                   "corner_deg": corner}
            t0 = time.perf_counter()
            try:
                m = fm.mesh_shape(solid, [fm.Uniform(spacing=h)], kind="solid", order=order,
                                  feature_size=feature_size(fm, args.feature_size))
            except Exception as exc:   # every failure is a row of the benchmark
                row.update(ok=False, error="%s: %s" % (type(exc).__name__, str(exc)[:300]),
                           time=time.perf_counter() - t0)
                print("ROW " + json.dumps(row), flush=True)
                continue
            row["time"] = time.perf_counter() - t0
            tets = m.corner_elements()
            row["digest"] = mesh_digest(m.nodes, m.elements)
            q = quality.tet_summary(m.nodes, tets)
            bnd = boundary_of(tets)
            st = m.stats
            conforming = bool(st.get("conforming", False))
            if m.boundary is not None:
                mb = np.sort(m.boundary[:, :3], axis=1)
                conforming = conforming and len(mb) == len(bnd) and np.array_equal(
                    np.unique(mb, axis=0), np.unique(np.sort(bnd, axis=1), axis=0))
            vol = m.volume()
            row.update(ok=True, conforming=conforming, closed=closed_manifold(bnd),
                       inverted=q["inverted"], volume_error=(vol - ref_vol) / ref_vol,
                       min_dih=q.get("min_dihedral_deg", 0.0), p1_dih=q.get("p1_dihedral_deg", 0.0),
                       nodes=len(m.nodes), elements=len(tets),
                       stages={"t_" + k: round(v, 3) for k, v in stage_times(st).items()})
            away = p1_away(m.nodes, tets, cusps, h)
            if away is not None:
                row["p1_away_cusp"], row["near_cusp"] = away
            if order == 2:
                j = quality.tet10_jacobian_ratios(m.nodes, m.elements)
                row["tet10_nonpositive"] = int((j.min(axis=1) <= 0).sum())
            if "pipeline" in st:
                row["pipeline"] = st["pipeline"]
            print("ROW " + json.dumps(row), flush=True)
    return 0


# ------------------------------------------------------------------ Gmsh worker (bench venv)

def gmsh_worker(args):
    import gmsh
    gmsh.initialize()
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.option.setNumber("General.NumThreads", 1)
    for k in ("Mesh.MaxNumThreads1D", "Mesh.MaxNumThreads2D", "Mesh.MaxNumThreads3D"):
        gmsh.option.setNumber(k, 1)
    gmsh.option.setNumber("Mesh.Algorithm3D", 10)
    gmsh.option.setNumber("Mesh.Optimize", 1)
    gmsh.option.setNumber("Mesh.MeshSizeMin", args.size)
    gmsh.option.setNumber("Mesh.MeshSizeMax", args.size)
    gmsh.model.occ.importShapes(args.step)
    gmsh.model.occ.synchronize()
    out = {}
    t0 = time.perf_counter()
    try:
        gmsh.model.mesh.generate(2)
        t1 = time.perf_counter()
        gmsh.model.mesh.generate(3)
        t2 = time.perf_counter()
        out.update(ok=True, time=t2 - t0, time_2d=t1 - t0)
        tags, coords, _ = gmsh.model.mesh.getNodes()
        x = np.zeros((int(tags.max()) + 1, 3))
        x[tags.astype(np.int64)] = coords.reshape(-1, 3)
        types, _, enodes = gmsh.model.mesh.getElements(3)
        tets = np.concatenate([en for et, en in zip(types, enodes) if et == 4]
                              ).reshape(-1, 4).astype(np.int64)
        used = np.unique(tets)
        remap = np.full(len(x), -1, np.int64)
        remap[used] = np.arange(len(used))
        np.savez(args.out, nodes=x[used], tets=remap[tets].astype(np.int32))
        out.update(nodes=int(len(used)), elements=int(len(tets)))
    except Exception as exc:   # Gmsh's own failure is a row too
        out.update(ok=False, error=str(exc)[:300], time=time.perf_counter() - t0)
    gmsh.finalize()
    print("GMSH " + json.dumps(out), flush=True)
    return 0


def run_gmsh(benchpy, brep, size, timeout):
    out = brep[:-5] + "_gmsh_%.6g.npz" % size
    env = dict(os.environ, OMP_NUM_THREADS="1")
    try:
        res = subprocess.run([benchpy, os.path.abspath(__file__), "--gmsh-worker", brep,
                              "--size", repr(size), "--out", out], capture_output=True,
                             text=True, env=env, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"ok": False, "error": "time-out after %d s" % timeout}
    lines = [ln for ln in res.stdout.splitlines() if ln.startswith("GMSH ")]
    if not lines:
        return {"ok": False, "error": "gmsh process failed: %s" % res.stderr[-300:]}
    g = json.loads(lines[-1][5:])
    if g.get("ok"):
        sys.path.insert(0, ROOT)
        from freecad_fuzzymesh.core import quality
        d = np.load(out)
        x, t = d["nodes"], d["tets"]
        v = quality.tet_volumes(x, t)
        if (v < 0).sum() > len(v) / 2:
            t = t[:, [0, 2, 1, 3]]
        q = quality.tet_summary(x, t)
        g.update(min_dih=q["min_dihedral_deg"], p1_dih=q["p1_dihedral_deg"],
                 inverted=q["inverted"], volume=float(quality.tet_volumes(x, t).sum()))
    return g


def gmsh_available(benchpy):
    if not benchpy or not os.path.exists(benchpy):
        return False
    return subprocess.run([benchpy, "-c", "import gmsh"], capture_output=True).returncode == 0


# ------------------------------------------------------------------ driver

def run_file(step, settings, timeout, feature=None):
    cmd = ["/usr/bin/python3", os.path.abspath(__file__), "--ours-worker", step,
           "--settings", settings] + (["--feature-size", feature] if feature else [])
    rows = []
    try:
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        out, err, code = res.stdout, res.stderr, res.returncode
    except subprocess.TimeoutExpired as exc:
        out = exc.stdout.decode() if isinstance(exc.stdout, bytes) else (exc.stdout or "")
        err, code = "time-out after %d s" % timeout, -1
    for line in out.splitlines():
        if line.startswith("ROW "):
            rows.append(json.loads(line[4:]))
    if code != 0:
        rows.append({"file": os.path.basename(step), "solid": 0, "setting": "*", "ok": False,
                     "error": "worker exit %d: %s" % (code, err.strip().splitlines()[-1:]
                                                      if err.strip() else "")})
    return rows


def fmt_row(r):
    head = "%-34s s%-2d %-4s" % (r["file"][:34], r["solid"], r["setting"])
    if not r.get("ok"):
        return head + "  FAILED  " + r.get("error", "")
    s = ("%s h=%-8.4g %s%s inv=%d vol=%+7.3f%%%s dih=%5.1f p1=%5.1f n=%7d e=%8d t=%6.2fs"
         % (head, r["h"], "C" if r["conforming"] else "-", "M" if r["closed"] else "-",
            r["inverted"], 100 * r["volume_error"], r["volume_ref"], r["min_dih"], r["p1_dih"],
            r["nodes"], r["elements"], r["time"]))
    if "tet10_nonpositive" in r:
        s += " jac<=0:%d" % r["tet10_nonpositive"]
    if r.get("wedge_deg", 180) < 10:
        s += " wedge=%.1f" % r["wedge_deg"]
    if r.get("corner_deg", 180) < 10:
        s += " corner=%.2f" % r["corner_deg"]
    if "p1_away_cusp" in r:
        s += " (p1=%.1f beyond h of the cusp, %d elements within)" % (r["p1_away_cusp"],
                                                                     r["near_cusp"])
    g = r.get("gmsh")
    if g:
        if g.get("ok"):
            s += " | gmsh e=%8d dih=%5.1f p1=%5.1f t=%6.2fs" % (g["elements"], g["min_dih"],
                                                              g["p1_dih"], g["time"])
        else:
            s += " | gmsh FAILED %s" % g.get("error", "")[:80]
    return s


def summary(rows, setting):
    rs = [r for r in rows if r.get("setting") == setting]
    ok = [r for r in rs if r.get("ok")]
    n = len(rs)
    good = [r for r in ok if r["conforming"] and r["closed"] and r["inverted"] == 0]
    vol1 = [r for r in good if abs(r["volume_error"]) <= 0.01]
    dih5 = [r for r in good if r["min_dih"] >= 5.0]
    dih5_or_cad = [r for r in good if r["min_dih"] >= 5.0 or r["min_dih"] >= 0.9 * r["wedge_deg"]]
    cusp = [r for r in good if r["min_dih"] < 5.0 and r not in dih5_or_cad
            and r.get("corner_deg", 180) < CUSP_DEG]
    p125 = [r for r in good if r["p1_dih"] >= 25.0]
    p1cusp = [r for r in good if r["p1_dih"] < 25.0 and r.get("corner_deg", 180) < CUSP_DEG]
    line = ("setting %-4s: %d solids, %d meshed, %d conforming+closed+valid, vol<=1%%: %d, "
            "min dih>=5: %d (or the CAD's wedge: %d; under 5 with a face corner under 1 "
            "degree: %d), p1>=25: %d (under 25 with a face corner under 1 degree: %d), "
            "elements %d, time %.1f s"
            % (setting, n, len(ok), len(good), len(vol1), len(dih5), len(dih5_or_cad), len(cusp),
               len(p125), len(p1cusp), sum(r["elements"] for r in ok),
               sum(r["time"] for r in ok)))
    both = [r for r in ok if r.get("gmsh", {}).get("ok")]
    if both:
        ours_t = sum(r["time"] for r in both)
        gm_t = sum(r["gmsh"]["time"] for r in both)
        ratios = sorted(r["time"] / max(r["gmsh"]["time"], 1e-9) for r in both)
        med = ratios[len(ratios) // 2] if len(ratios) % 2 else 0.5 * (
            ratios[len(ratios) // 2 - 1] + ratios[len(ratios) // 2])
        line += ("\n              beside gmsh on %d solids: elements %d vs %d (%.3f), time %.1f s vs "
                 "%.1f s (ratio %.2f), median per-solid time ratio %.2f, gmsh min dih < 5: %d"
                 % (len(both), sum(r["elements"] for r in both),
                    sum(r["gmsh"]["elements"] for r in both),
                    sum(r["elements"] for r in both) / max(1, sum(r["gmsh"]["elements"] for r in both)),
                    ours_t, gm_t, ours_t / max(gm_t, 1e-9), med,
                    sum(1 for r in both if r["gmsh"]["min_dih"] < 5.0)))
    return line


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dir", nargs="?")
    ap.add_argument("--files", help="comma-separated file names within DIR")
    ap.add_argument("--settings", default=DEFAULT_SETTINGS)
    ap.add_argument("--gmsh-factor", type=float, default=1.0)
    ap.add_argument("--benchpy", default="/work/benchenv/bin/python")
    ap.add_argument("--no-gmsh", action="store_true")
    ap.add_argument("--json")
    ap.add_argument("--timeout", type=int, default=1800)
    ap.add_argument("--feature-size", help="the geometry's pattern: on (default), off, or "
                    "FeatureSize arguments as key=value,... (e.g. per_radian=2,layers=3)")
    ap.add_argument("--same-as", help="a --json file of an earlier run: say on which solids "
                    "the meshes are the same")
    ap.add_argument("--ours-worker")
    ap.add_argument("--gmsh-worker")
    ap.add_argument("--size", type=float)
    ap.add_argument("--out")
    args = ap.parse_args()
    os.makedirs(WORK, exist_ok=True)
    if args.ours_worker:
        args.step = args.ours_worker
        return ours_worker(args)
    if args.gmsh_worker:
        args.step = args.gmsh_worker
        return gmsh_worker(args)
    corpus = args.dir or default_corpus()
    if not corpus or not os.path.isdir(corpus):
        print("no corpus folder: give DIR or set FUZZYMESH_CORPUS", file=sys.stderr)
        return 2
    files = sorted(f for f in os.listdir(corpus) if f.lower().endswith((".step", ".stp")))
    if args.files:
        want = set(args.files.split(","))
        files = [f for f in files if f in want]
    use_gmsh = not args.no_gmsh and gmsh_available(args.benchpy)
    print("bench_corpus: %s, commit %s, %s, processor %s, gmsh %s (size factor %g), "
          "feature size %s" % (corpus, git_describe(), time.strftime("%Y-%m-%d %H:%M"),
                               processor(), "on" if use_gmsh else "off", args.gmsh_factor,
                               args.feature_size or "on"))
    rows = []
    for f in files:
        frows = run_file(os.path.join(corpus, f), args.settings, args.timeout,
                         args.feature_size)
        for r in frows:
            if use_gmsh and r.get("ok") is not None and "brep" in r and r.get("order") == 1:
                r["gmsh"] = run_gmsh(args.benchpy, r["brep"], args.gmsh_factor * r["h"],
                                     args.timeout)
            print(fmt_row(r), flush=True)
        rows.extend(frows)
    print()
    for s in args.settings.split(","):
        print(summary(rows, s))
    if args.same_as:
        with open(args.same_as) as fh:
            print(same_meshes(rows, json.load(fh)["rows"]))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"commit": git_describe(), "processor": processor(), "rows": rows}, fh,
                      indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
