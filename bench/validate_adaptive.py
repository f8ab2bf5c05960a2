# SPDX-License-Identifier: LGPL-2.1-or-later
"""Adaptive meshing from CalculiX results, validated (docs/adaptive.md).

Three cases, each solved by CalculiX through FreeCAD's analysis (the loop's own path):

plate     the plate with a hole in tension of docs/validation.md (quarter model, tetra10):
          the families of bench/validate_plate_hole.py (uniform h; Uniform(3) + Hole) beside
          the adaptive loop from a coarse uniform mesh, with the stress concentration factor
          Kt (the thickness average of sigma_xx on the rim line over the net-section stress,
          as there) against Heywood's 2 + (1 - d/W)^3, and the estimated error, against DOFs
lbracket  an L-shaped plate with a sharp re-entrant corner (tetra10), fixed at one arm and
          loaded in shear at the other: estimated error against DOFs for uniform refinement
          and for the loop, with the fitted rates
corpus    ../shared/corpus/step/caxif_xr1_lbracket.step (CAx-IF test bracket): its three foot
          holes held, 5 kN on the upright's hole, sideways; the loop from a coarse mesh with
          the defaults (the geometry's pattern on), the largest displacement its quantity

    /usr/bin/python3 bench/validate_adaptive.py [--case plate|lbracket|corpus|all]
                                                [--img docs/img] [--quick]

Prints the tables of docs/adaptive.md with the commit and processor, and draws the PNG
figures into --img.  CalculiX runs on one thread (OMP_NUM_THREADS=1), so solve times
compare between the families.
"""
import argparse
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
sys.path.insert(0, HERE)
os.environ.setdefault("OMP_NUM_THREADS", "1")
from _provenance import table  # noqa: E402
import validate_plate_hole as vp  # noqa: E402

CORPUS = os.environ.get("FUZZYMESH_CORPUS",
                        os.path.join(os.path.dirname(os.path.dirname(HERE)), "shared", "corpus",
                                     "step"))


def freecad():
    from freecad_fuzzymesh import freecad_env
    return freecad_env.ensure()


def quiet():
    """FreeCAD's CalculiX writer prints its material sets: keep stdout for the tables."""
    import contextlib
    return contextlib.redirect_stdout(sys.stderr)


# ------------------------------------------------------------------------------ plate

def plate_analysis(doc, patterns, feature_size=False):
    """The quarter plate of validate_plate_hole.py as a FreeCAD analysis.  The patterns
    alone by default, as there: the study compares them (the geometry's pattern would give
    the 2 mm plate two element layers through its thickness at every spacing)."""
    import freecad_fuzzymesh as fm
    from freecad_fuzzymesh.fem import analysis as an
    part = doc.addObject("Part::Feature", "Plate")
    part.Shape = vp.quarter_plate()
    doc.recompute()
    f = vp.faces(part.Shape)
    rim = [e for e in part.Shape.Edges if hasattr(e.Curve, "Radius")][0]
    pats = [p if not callable(p) else p(rim) for p in patterns]
    mesh = fm.make_mesh(doc, part, pats, order=2, feature_size=feature_size)
    doc.recompute()
    a = an.static_analysis(doc, part, mesh, fixed=None, pressure="%g MPa" % vp.SIGMA,
                           pressure_faces=f["End"], youngs_modulus="%g MPa" % vp.E,
                           poisson_ratio="%g" % vp.NU)
    doc.ConstraintPressure.Reversed = True                     # tension
    an.add_displacement(a, part, f["SymX"], "x", "SymX")
    an.add_displacement(a, part, f["SymY"], "y", "SymY")
    corner = [i for i, p in enumerate(part.Shape.Vertexes)
              if abs(p.X - vp.L) < 1e-9 and abs(p.Y - vp.W / 2) < 1e-9 and abs(p.Z) < 1e-9]
    an.add_displacement(a, part, ["Vertex%d" % (corner[0] + 1)], "z", "HoldZ")
    doc.recompute()
    return part, mesh, a


def kt(result, mesh):
    """Kt as bench/validate_plate_hole.py takes it, from the result object's nodal sigma_xx:
    its thickness average on the rim line at x = 0 over the net-section stress."""
    X = mesh.nodes
    ids = np.asarray(result.NodeNumbers) - 1
    sxx = np.asarray(result.NodeStressXX)
    on = (np.abs(X[ids, 0]) < 1e-6) & (np.abs(np.hypot(X[ids, 0], X[ids, 1]) - vp.D / 2) < 1e-6)
    z, s = X[ids[on], 2], sxx[on]
    o = np.argsort(z)
    z, s = z[o], s[o]
    mean = np.sum(0.5 * (s[1:] + s[:-1]) * np.diff(z)) / (z[-1] - z[0])
    return mean / (vp.SIGMA * vp.W / (vp.W - vp.D))


def fixed_mesh_row(label, build, quantity):
    """Mesh (``build(doc)`` -> part, mesh, analysis), solve and estimate one fixed mesh: a
    history-like row; ``quantity(result, estimate)`` its quantity of interest."""
    FreeCAD = freecad()
    import freecad_fuzzymesh as fm
    from freecad_fuzzymesh.fem import analysis as an
    doc = FreeCAD.newDocument("fixed")
    try:
        t = time.perf_counter()
        part, mesh, a = build(doc)
        t_mesh = time.perf_counter() - t
        with quiet():
            job = an.CcxJob(a)
            res = job.run()
        t = time.perf_counter()
        est = fm.estimate_error(a)
        t_est = time.perf_counter() - t
        return dict(label=label, nodes=len(est.nodes), dofs=est.dofs, error=est.relative,
                    quantity=quantity(res, est), t_mesh=t_mesh, t_solve=job.seconds,
                    t_estimate=t_est)
    finally:
        FreeCAD.closeDocument(doc.Name)


def solve_family(label, patterns):
    """One fixed plate mesh with *patterns*: its row, the quantity Kt."""
    return fixed_mesh_row(label, lambda doc: plate_analysis(doc, patterns),
                          lambda res, est: kt(res, est.mesh))


def plate(args):
    FreeCAD = freecad()
    import freecad_fuzzymesh as fm
    ref = vp.heywood()
    print(table("Plate with a hole in tension: Kt and the estimated error against DOFs"))
    print("Heywood Kt = %.4f; tetra10; CalculiX %s thread(s)" % (ref,
                                                                  os.environ["OMP_NUM_THREADS"]))
    print("| mesh | settings | nodes | DOFs | est. error | Kt | Kt vs Heywood | mesh s | "
          "solve s | estimate s |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|")

    def show(fam, r):
        print("| %s | %s | %d | %d | %.3f %% | %.4f | %+.2f %% | %.2f | %.1f | %.2f |"
              % (fam, r["label"], r["nodes"], r["dofs"], 100 * r["error"], r["quantity"],
                 100 * (r["quantity"] / ref - 1), r["t_mesh"], r["t_solve"], r["t_estimate"]),
              flush=True)
    uniform = vp.UNIFORM[:2] if args.quick else vp.UNIFORM
    hole = vp.HOLE[:2] if args.quick else vp.HOLE
    fams = {"uniform": [], "hole": []}
    for h in uniform:
        r = solve_family("h = %g" % h, [fm.Uniform(h)])
        fams["uniform"].append(r)
        show("uniform", r)
    for base, fine in hole:
        r = solve_family("h = %g, rim %g" % (base, fine),
                         [fm.Uniform(base), lambda rim, fine=fine: fm.Hole(
                             rim, spacing=fine, extent=vp.HOLE_EXTENT, depth=vp.T)])
        fams["hole"].append(r)
        show("hole", r)
    # the adaptive loop from a coarse uniform mesh, Kt its quantity of interest
    base = 5.0
    doc = FreeCAD.newDocument("adaptive")
    try:
        part, mesh, a = plate_analysis(doc, [fm.Uniform(base)])
        with quiet():
            hist = fm.adapt(a, target_error=0.005, max_steps=2 if args.quick else 6,
                            quantity=kt, quantity_tol=0.005, max_ratio=3.0)
        if args.img:
            top_view(mesh.Proxy.mesh, os.path.join(args.img, "adapt_plate_mesh.png"),
                     "adapted mesh, step %d: %d nodes" % (hist[-1]["step"], hist[-1]["nodes"]))
    finally:
        FreeCAD.closeDocument(doc.Name)
    for r in hist:
        r = dict(r, label="step %d" % r["step"])
        show("adaptive", r)
    print(hist.reason)
    within = {k: [r for r in v if abs(r["quantity"] / ref - 1) <= 0.01]
              for k, v in dict(fams, adaptive=list(hist)).items()}
    best = {k: min(v, key=lambda r: r["dofs"]) if v else None for k, v in within.items()}
    for k, r in best.items():
        print("%s: %s" % (k, "no mesh within 1 % of Heywood" if r is None else
                          "fewest DOFs within 1 %% of Heywood: %d (%s, Kt %+.2f %%)"
                          % (r["dofs"], r.get("label", "step %d" % r.get("step", -1)),
                             100 * (r["quantity"] / ref - 1))))
    # a mesh that lands within 1 % by chance is not a converged answer: from which mesh on
    # (in the order of refinement, the loop's steps) does every later one stay within 1 %?
    for k, rows in dict(fams, adaptive=list(hist)).items():
        ok = [abs(r["quantity"] / ref - 1) <= 0.01 for r in rows]
        first = next((i for i in range(len(rows)) if all(ok[i:])), None)
        print("%s: %s" % (k, "the last mesh is not within 1 %" if first is None else
                          "within 1 %% from %d DOFs on (%s)"
                          % (rows[first]["dofs"], rows[first].get(
                              "label", "step %d" % rows[first].get("step", -1)))))
    if best["adaptive"] and best["hole"] and best["uniform"]:
        print("adaptive / Hole pattern DOFs: %.2f; uniform / adaptive DOFs: %.1f"
              % (best["adaptive"]["dofs"] / best["hole"]["dofs"],
                 best["uniform"]["dofs"] / best["adaptive"]["dofs"]))
    if args.img:
        from freecad_fuzzymesh.core.plots import plot_convergence
        series = [(name, [r["dofs"] for r in fams[name]], [r["error"] for r in fams[name]],
                   [r["quantity"] for r in fams[name]]) for name in ("uniform", "hole")]
        series[1] = ("Uniform(3) + Hole pattern",) + series[1][1:]
        plot_convergence(hist, path=os.path.join(args.img, "adapt_plate.png"), series=series,
                         quantity_label="Kt", reference=("Heywood", ref),
                         title="Plate with a hole in tension (tetra10)")
    return hist


def top_view(mesh, path, title):
    """The boundary triangles of a solid mesh seen from +z, drawn as lines."""
    from matplotlib.figure import Figure
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.collections import LineCollection
    B = mesh.boundary[:, :3]
    X = mesh.nodes
    top = B[np.all(np.abs(X[B, 2] - X[:, 2].max()) < 1e-6, axis=1)]
    segs = X[top][:, [0, 1, 2, 0], :2]
    fig = Figure(figsize=(7.5, 2.2 * (np.ptp(X[:, 1]) / np.ptp(X[:, 0])) * 3 + 0.6))
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    ax.add_collection(LineCollection(segs, linewidths=0.3, colors="k"))
    ax.set_xlim(X[:, 0].min(), X[:, 0].max())
    ax.set_ylim(X[:, 1].min(), X[:, 1].max())
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=130)


# --------------------------------------------------------------------------- L-bracket

LB = dict(a=100.0, b=50.0, t=10.0)       # outer size, arm width, thickness (mm)
# the corner is singular: the loop would refine it without end, and the face sampler's
# lattice at the finest spacing of a 7500 mm^2 face sets a floor (cad.domain)
LB_MIN_SPACING = 0.3


def l_shape():
    import Part
    a, b, t = LB["a"], LB["b"], LB["t"]
    return Part.makeBox(a, a, t).cut(Part.makeBox(a - b, a - b, t, __import__(
        "FreeCAD").Vector(b, b, 0))).Solids[0]


def lbracket_analysis(doc, spacing, feature_size=False):
    """The L: the arm end x = a fixed, 20 kN along y on the other arm's end y = a: it bends
    about the re-entrant edge at (b, b).  Uniform means uniform: without the geometry's pattern
    by default."""
    import freecad_fuzzymesh as fm
    from freecad_fuzzymesh.fem import analysis as an
    part = doc.addObject("Part::Feature", "LPlate")
    part.Shape = l_shape()
    doc.recompute()
    a = LB["a"]
    fixed = an.faces_where(part.Shape, lambda c: abs(c.x - a) < 1e-9)
    loaded = an.faces_where(part.Shape, lambda c: abs(c.y - a) < 1e-9)
    mesh = fm.make_mesh(doc, part, [fm.Uniform(spacing)], order=2, feature_size=feature_size)
    doc.recompute()
    edge = next("Edge%d" % (i + 1) for i, e in enumerate(part.Shape.Edges)
                if abs(e.Vertexes[0].X - e.Vertexes[-1].X) < 1e-9 and abs(e.Vertexes[0].Z
                                                                         - e.Vertexes[-1].Z) < 1e-9)
    an_ = an.static_analysis(doc, part, mesh, fixed=fixed, force="20 kN", force_faces=loaded,
                             force_direction_edge=edge)
    doc.recompute()
    return part, mesh, an_


def slope(rows, last=None):
    d = np.array([r["dofs"] for r in rows], float)
    e = np.array([r["error"] for r in rows], float)
    if last:
        d, e = d[-last:], e[-last:]
    return float(np.polyfit(np.log(d), np.log(e), 1)[0]) if len(d) > 1 else float("nan")


def lbracket(args):
    FreeCAD = freecad()
    import freecad_fuzzymesh as fm
    from freecad_fuzzymesh.fem import analysis as an
    print(table("L-shaped plate, sharp re-entrant corner: estimated error against DOFs"))
    print("| mesh | settings | nodes | DOFs | est. error | max von Mises | mesh s | solve s | "
          "estimate s |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|")
    uniform = []
    for h in ((10.0, 7.0) if args.quick else (10.0, 7.0, 5.0, 3.5, 2.5)):
        r = fixed_mesh_row("h = %g" % h, lambda doc: lbracket_analysis(doc, h),
                           lambda res, est: max(res.vonMises))
        uniform.append(r)
        print("| uniform | %s | %d | %d | %.3f %% | %.1f | %.2f | %.1f | %.2f |"
              % (r["label"], r["nodes"], r["dofs"], 100 * r["error"], r["quantity"],
                 r["t_mesh"], r["t_solve"], r["t_estimate"]), flush=True)
    doc = FreeCAD.newDocument("lba")
    try:
        part, mesh, a = lbracket_analysis(doc, 10.0)
        with quiet():
            hist = fm.adapt(a, target_error=0.002, max_steps=2 if args.quick else 6,
                            quantity="max_von_mises", quantity_tol=1e-6, max_ratio=3.0,
                            min_spacing=LB_MIN_SPACING)
        if args.img:
            top_view(mesh.Proxy.mesh, os.path.join(args.img, "adapt_lbracket_mesh.png"),
                     "L-shaped plate, adapted, step %d: %d nodes"
                     % (hist[-1]["step"], hist[-1]["nodes"]))
    finally:
        FreeCAD.closeDocument(doc.Name)
    for r in hist:
        print("| adaptive | step %d | %d | %d | %.3f %% | %.1f | %.2f | %.1f | %.2f |"
              % (r["step"], r["nodes"], r["dofs"], 100 * r["error"], r["quantity"],
                 r["t_mesh"], r["t_solve"], r["t_estimate"]), flush=True)
    print(hist.reason)
    print("rate (slope of log error against log DOFs): uniform %.3f (last three %.3f); "
          "adaptive %.3f (steps 1 on %.3f, last three %.3f); tetra10 on a smooth problem "
          "-0.667, uniform refinement at this corner about -0.18 (its exponent 0.544 / 3)"
          % (slope(uniform), slope(uniform, 3), slope(hist), slope(list(hist)[1:]),
             slope(hist, 3)))
    if args.img:
        from freecad_fuzzymesh.core.plots import plot_convergence
        plot_convergence(hist, path=os.path.join(args.img, "adapt_lbracket.png"),
                         series=[("uniform", [r["dofs"] for r in uniform],
                                  [r["error"] for r in uniform],
                                  [r["quantity"] for r in uniform])],
                         quantity_label="max von Mises [MPa]",
                         title="L-shaped plate, re-entrant corner (tetra10)")
    return uniform, hist


# ------------------------------------------------------------------------------ corpus

CORPUS_PART = "caxif_xr1_lbracket.step"


def corpus(args):
    FreeCAD = freecad()
    import Part
    import freecad_fuzzymesh as fm
    from freecad_fuzzymesh.fem import analysis as an
    path = os.path.join(CORPUS, CORPUS_PART)
    if not os.path.exists(path):
        print("corpus part %s not found (set FUZZYMESH_CORPUS)" % path)
        return None
    print(table("Corpus part %s: the adaptive loop start to finish" % CORPUS_PART))
    doc = FreeCAD.newDocument("corpus")
    try:
        part = doc.addObject("Part::Feature", "Bracket")
        part.Shape = Part.read(path).Solids[0]
        doc.recompute()
        s = part.Shape
        # the foot (y in [0, 10]) is bolted through its three holes; the upright (x in
        # [0, 10]) is pulled sideways (+x) through its hole by 5 kN
        foot = ["Face%d" % (i + 1) for i, f in enumerate(s.Faces)
                if type(f.Surface).__name__ == "Cylinder" and f.CenterOfMass.y < 10.0]
        upright = ["Face%d" % (i + 1) for i, f in enumerate(s.Faces)
                   if type(f.Surface).__name__ == "Cylinder" and f.CenterOfMass.y > 10.0]
        along_x = next("Edge%d" % (i + 1) for i, e in enumerate(s.Edges)
                       if hasattr(e.Curve, "Direction") and abs(abs(e.Curve.Direction.x) - 1)
                       < 1e-9)
        base = round(s.BoundBox.DiagonalLength / 20.0, 2)
        mesh = fm.make_mesh(doc, part, [fm.Uniform(base)], order=2)
        doc.recompute()
        a = an.static_analysis(doc, part, mesh, fixed=foot, force="5 kN",
                               force_faces=upright, force_direction_edge=along_x)
        doc.recompute()
        print("%s: %d faces; foot holes %s held, 5 kN along +x on the upright's hole %s; "
              "start: Uniform(%g), tetra10" % (CORPUS_PART, len(s.Faces), ",".join(foot),
                                               ",".join(upright), base))
        with quiet():
            # the largest displacement, not the peak stress: the inner edge of the L is a
            # sharp re-entrant corner, where the peak stress grows without end under refinement
            hist = fm.adapt(a, target_error=0.02, max_steps=2 if args.quick else 5,
                            quantity="max_displacement", quantity_tol=0.005, max_ratio=3.0)
        print(hist.table())
        if args.img:
            from freecad_fuzzymesh.core.plots import plot_convergence
            plot_convergence(hist, path=os.path.join(args.img, "adapt_corpus.png"),
                             quantity_label="max displacement [mm]",
                             title="%s, 5 kN on the upright (tetra10)" % CORPUS_PART)
        if args.save:
            doc.saveAs(os.path.abspath(args.save))
    finally:
        FreeCAD.closeDocument(doc.Name)
    return hist


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", choices=("plate", "lbracket", "corpus", "all"), default="all")
    ap.add_argument("--img", help="write the figures (PNG) into this folder, e.g. docs/img")
    ap.add_argument("--quick", action="store_true", help="fewer meshes and steps")
    ap.add_argument("--save", help="corpus case: save the adapted document here (.FCStd)")
    args = ap.parse_args(argv)
    if args.img:
        os.makedirs(args.img, exist_ok=True)
    if args.case in ("plate", "all"):
        plate(args)
    if args.case in ("lbracket", "all"):
        lbracket(args)
    if args.case in ("corpus", "all"):
        corpus(args)


if __name__ == "__main__":
    main()
