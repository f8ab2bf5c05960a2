# SPDX-License-Identifier: LGPL-2.1-or-later
"""Delaunay kernel against scipy.spatial.Delaunay (Qhull), 2-D and 3-D, and against CGAL
in 3-D.

    /usr/bin/python3 bench/bench_delaunay.py            # 1e5 and 1e6 points (a few minutes:
                                                        # Qhull needs about a minute at 1e6 3-D)
    /usr/bin/python3 bench/bench_delaunay.py --quick    # 1e4 and 1e5
    ... --no-scipy --no-cgal --benchpy /work/benchenv/bin/python

CGAL (``Delaunay_triangulation_3`` of CGAL's Python bindings, PyPI ``cgal``, serial, its
range insertion with its own spatial sort) runs in the benchmark-only virtual environment
(``--benchpy``), in a fresh process per size, on the same points (handed over as a .npy
file); it is never a dependency of FuzzyMesh.  Its time is the ``insert`` call, which
includes the bindings' copy of the Python list of points into C++ (best of 3 at the smaller
size, one run at the larger); its memory is the growth of the process's resident set over
that call (the input list excluded).  The commit and the processor are printed with the
tables (``bench/_provenance.py``).

Prints, for uniform random points in the unit cube / square, our wall time (best of 5 runs at
the smaller size, of 3 at the larger) and scipy's (one run), the speed-up, time(1e6)/time(1e5), and our peak memory
in bytes per point.  Peak memory is measured in a fresh subprocess per size: the resident-set
high-water mark (VmHWM) after the run minus the same mark after importing numpy,
building/loading the kernel and creating the input points, with the returned array alive -- so it counts everything the
triangulation allocates, the returned array included, and not the caller's input array
(24 bytes a point, shown separately).  The kernel's own allocator accounting (capacities
counted, touched or not) is printed too.  Figures from a machine shared with other jobs
vary from run to run; the CPU load at the start is printed with them.
"""
import json
import os
import subprocess
import sys
import time

import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
sys.path.insert(0, HERE)

from freecad_fuzzymesh.core import delaunay  # noqa: E402
from _provenance import table  # noqa: E402

BENCHPY = "/work/benchenv/bin/python"

_CGAL_CHILD = r"""
import json, sys, time
import numpy as np
from CGAL.CGAL_Kernel import Point_3
from CGAL.CGAL_Triangulation_3 import Delaunay_triangulation_3

def rss():
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024

P = np.load(sys.argv[1])
repeat = int(sys.argv[2])
pts = [Point_3(float(x), float(y), float(z)) for x, y, z in P]
best = best_cpu = float("inf")
for k in range(repeat):
    before = rss()
    T = Delaunay_triangulation_3()
    t, c = time.perf_counter(), time.process_time()
    T.insert(pts)
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    if k == 0:
        grown = rss() - before
        cells = T.number_of_finite_cells()
    best, best_cpu = min(best, wall), min(best_cpu, cpu)
    del T
import CGAL
print(json.dumps({"wall": best, "cpu": best_cpu, "rss_delta": grown, "cells": cells,
                  "version": getattr(CGAL, "__version__", "?")}))
"""


def cgal_3d(pts, repeat, benchpy):
    """CGAL's 3-D Delaunay of *pts* in the benchmark venv: wall, cpu, rss growth, cells."""
    with tempfile.TemporaryDirectory(prefix="fm_cgal_") as d:
        path = os.path.join(d, "points.npy")
        np.save(path, np.ascontiguousarray(pts, dtype=np.float64))
        res = subprocess.run([benchpy, "-c", _CGAL_CHILD, path, str(repeat)],
                             capture_output=True, text=True)
    if res.returncode != 0:
        raise RuntimeError("CGAL run failed in %s: %s" % (benchpy, res.stderr.strip()[-500:]))
    return json.loads(res.stdout.strip().splitlines()[-1])

_MEM_CHILD = r"""
import json, resource, sys
import numpy as np

def hwm():
    # the process's own RSS high-water mark; ru_maxrss would include the parent's, since
    # Linux keeps it across fork and exec
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024

sys.path.insert(0, %(root)r)
from freecad_fuzzymesh.core import delaunay
dim, n = %(dim)d, %(n)d
delaunay.delaunay_3d(np.random.default_rng(1).random((10, 3)))   # build + load
delaunay.delaunay_2d(np.random.default_rng(1).random((10, 2)))
pts = np.random.default_rng(0).random((n, dim))
base = hwm()
cls = delaunay.Delaunay3D if dim == 3 else delaunay.Delaunay2D
d = cls(pts)
acct = d.allocated_bytes(peak=True)
del d
out = (delaunay.delaunay_3d if dim == 3 else delaunay.delaunay_2d)(pts)
peak = hwm()
print(json.dumps({"rss_delta": peak - base, "out_bytes": out.nbytes, "acct_peak": acct,
                  "cells": len(out)}))
"""


def peak_memory(dim, n):
    """Peak RSS growth of one triangulation of n points (fresh process), in bytes."""
    code = _MEM_CHILD % {"root": os.path.dirname(HERE), "dim": dim, "n": n}
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


def timed(fn, pts, repeat):
    """Best wall time and best CPU time (process_time) of *repeat* runs."""
    best, best_cpu = float("inf"), float("inf")
    out = None
    for _ in range(repeat):
        out = None
        t, c = time.perf_counter(), time.process_time()
        out = fn(pts)
        best = min(best, time.perf_counter() - t)
        best_cpu = min(best_cpu, time.process_time() - c)
    return best, best_cpu, out


def main():
    quick = "--quick" in sys.argv
    no_scipy = "--no-scipy" in sys.argv
    benchpy = sys.argv[sys.argv.index("--benchpy") + 1] if "--benchpy" in sys.argv else BENCHPY
    no_cgal = "--no-cgal" in sys.argv or not os.path.exists(benchpy)
    if not no_cgal and subprocess.run([benchpy, "-c", "import CGAL"],
                                      capture_output=True).returncode != 0:
        print("(no CGAL in %s: pip install cgal there, or --no-cgal)" % benchpy)
        no_cgal = True
    sizes = (10 ** 4, 10 ** 5) if quick else (10 ** 5, 10 ** 6)
    try:
        import scipy.spatial
    except ImportError:
        scipy = None
        no_scipy = True
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print("Delaunay benchmark: uniform random points; %d CPUs, load average %.2f at start%s"
          % (os.cpu_count() or 0, load,
             " (shared machine: figures vary between runs)" if load > 0.5 else ""))
    print(table("Delaunay, uniform random points (numpy default_rng(0))"))
    delaunay.delaunay_3d(np.random.default_rng(1).random((10, 3)))  # build the kernel first
    results = {}
    for dim in (3, 2):
        ours = delaunay.delaunay_3d if dim == 3 else delaunay.delaunay_2d
        times = {}
        for n in sizes:
            pts = np.random.default_rng(0).random((n, dim))
            t_ours, c_ours, out = timed(ours, pts, 5 if n <= 10 ** 5 else 3)
            times[n] = (t_ours, c_ours)
            line = "%d-D n=%-8d ours %7.3f s wall %7.3f s cpu (%d %s)" % (
                dim, n, t_ours, c_ours, len(out), "tets" if dim == 3 else "triangles")
            if not no_scipy:
                t, c = time.perf_counter(), time.process_time()
                ref = scipy.spatial.Delaunay(pts)
                t_sp, c_sp = time.perf_counter() - t, time.process_time() - c
                line += " | scipy %8.3f s wall %8.3f s cpu (%d) | speed-up %5.1fx wall %5.1fx cpu" % (
                    t_sp, c_sp, len(ref.simplices), t_sp / t_ours, c_sp / c_ours)
                results[(dim, n)] = (t_ours, t_sp)
                del ref
            if dim == 3 and not no_cgal:
                cg = cgal_3d(pts, 3 if n <= 10 ** 5 else 1, benchpy)
                line += (" | CGAL %s %7.3f s wall %7.3f s cpu (%d) %5.0f bytes/point | "
                         "speed-up %5.2fx wall %5.2fx cpu" % (
                             cg["version"], cg["wall"], cg["cpu"], cg["cells"],
                             cg["rss_delta"] / n, cg["wall"] / t_ours, cg["cpu"] / c_ours))
            print(line, flush=True)
            del out
        print("%d-D time(%d)/time(%d) = %.2f wall, %.2f cpu" % (
            dim, sizes[1], sizes[0], times[sizes[1]][0] / times[sizes[0]][0],
            times[sizes[1]][1] / times[sizes[0]][1]))
        print(table("%d-D peak memory" % dim))
        for n in sizes:
            m = peak_memory(dim, n)
            print("%d-D n=%-8d peak memory %6.1f bytes/point (RSS high-water growth, returned array "
                  "of %.1f bytes/point included; +%d bytes/point for the caller's input); "
                  "kernel allocator peak %.1f bytes/point (capacities)"
                  % (dim, n, m["rss_delta"] / n, m["out_bytes"] / n, 8 * dim, m["acct_peak"] / n),
                  flush=True)
    return results


if __name__ == "__main__":
    main()
