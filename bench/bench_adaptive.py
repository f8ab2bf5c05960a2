# SPDX-License-Identifier: LGPL-2.1-or-later
"""The cost of each step of the adaptive loop at each size: meshing, solving, estimating,
and the result pattern's field (built from the estimate, and evaluated while the next mesh
is made), so that the estimate and the field can be held to never costing more than the
meshing.

    /usr/bin/python3 bench/bench_adaptive.py [--order 1|2] [spacing ...]

For each spacing h of the L-shaped plate of bench/validate_adaptive.py (its re-entrant
corner gives the estimate something to find): mesh it uniformly (t_mesh), solve with
CalculiX on one thread (t_solve), estimate (t_estimate: reading the result and the ZZ
estimate), build the result pattern's field (t_field: spacing, grading, point location)
and mesh again with it (t_remesh, of which t_eval answering the mesher's points).  The
last column compares (t_estimate + t_field + t_eval) with the meshing time of the two
meshes involved (the smaller of t_mesh and t_remesh).  The machine is shared: every step but
the solve is run ``--repeat`` times (default 3) and the fastest run counts, as timeit does;
CalculiX runs once.
"""
import argparse
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
sys.path.insert(0, HERE)
os.environ.setdefault("OMP_NUM_THREADS", "1")
from _provenance import table  # noqa: E402
import validate_adaptive as va  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--order", type=int, choices=(1, 2), default=2)
    ap.add_argument("--repeat", type=int, default=3,
                    help="runs of each step but the solve; the fastest counts (default 3)")
    ap.add_argument("spacings", nargs="*", type=float)
    args = ap.parse_args(argv)
    spacings = args.spacings or ([8.0, 5.0, 3.5, 2.5, 1.8] if args.order == 2
                                 else [4.0, 2.5, 1.6, 1.1, 0.8])
    FreeCAD = va.freecad()
    import freecad_fuzzymesh as fm
    from freecad_fuzzymesh.app import meshobject as mo
    from freecad_fuzzymesh.fem import analysis as an
    print(table("The adaptive loop's steps by size, L-shaped plate, %s, fastest of %d"
                % ("tetra10" if args.order == 2 else "tetra4", args.repeat)))
    print("| h | nodes | elements | t_mesh | t_solve | t_estimate | t_field | t_remesh "
          "(nodes) | t_eval | estimate + field / meshing |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for h in spacings:
        doc = FreeCAD.newDocument("bench")
        try:
            part, mesh, a = va.lbracket_analysis(doc, h)
            mesh.ElementOrder = "2nd" if args.order == 2 else "1st"
            job = mo.prepare_run(mesh)
            t_mesh = float("inf")
            for _ in range(args.repeat):
                t = time.perf_counter()
                m = mo.run_prepared(job)
                t_mesh = min(t_mesh, time.perf_counter() - t)
            mo.apply_mesh(mesh, m)
            mesh.purgeTouched()
            with va.quiet():
                ccx = an.CcxJob(a)
                ccx.run()
            t_est = t_field = t_remesh = t_eval = float("inf")
            shape, pats, settings = job
            for _ in range(args.repeat):
                t = time.perf_counter()
                est = fm.estimate_error(a)
                t_est = min(t_est, time.perf_counter() - t)
                t = time.perf_counter()
                pattern = fm.ResultRefinement(est, target_error=0.5 * est.relative,
                                              max_spacing=h)
                core = pattern.to_core()
                core.locator
                t_field = min(t_field, time.perf_counter() - t)
                eval0 = core.seconds
                t = time.perf_counter()
                m2 = fm.mesh_shape(shape, pats + [pattern], **settings)
                t_remesh = min(t_remesh, time.perf_counter() - t)
                t_eval = min(t_eval, core.seconds - eval0)
        finally:
            FreeCAD.closeDocument(doc.Name)
        ratio = (t_est + t_field + t_eval) / min(t_mesh, t_remesh)
        print("| %g | %d | %d | %.2f | %.1f | %.2f | %.3f | %.2f (%d) | %.3f | %.2f |"
              % (h, len(m.nodes), len(m.elements), t_mesh, ccx.seconds, t_est, t_field,
                 t_remesh, len(m2.nodes), t_eval, ratio), flush=True)


if __name__ == "__main__":
    main()
