# SPDX-License-Identifier: LGPL-2.1-or-later
"""Delaunay kernel against scipy.spatial.Delaunay (Qhull), 2-D and 3-D.

    /usr/bin/python3 bench/bench_delaunay.py            # 1e5 and 1e6 points (a few minutes:
                                                        # Qhull needs about a minute at 1e6 3-D)
    /usr/bin/python3 bench/bench_delaunay.py --quick    # 1e4 and 1e5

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

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

from freecad_fuzzymesh.core import delaunay  # noqa: E402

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
            print(line, flush=True)
            del out
        print("%d-D time(%d)/time(%d) = %.2f wall, %.2f cpu" % (
            dim, sizes[1], sizes[0], times[sizes[1]][0] / times[sizes[0]][0],
            times[sizes[1]][1] / times[sizes[0]][1]))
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
