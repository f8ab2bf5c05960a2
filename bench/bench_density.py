# SPDX-License-Identifier: LGPL-2.1-or-later
"""Spacing-field benchmarks and the node generator's packing constants.

    /usr/bin/python3 bench/bench_density.py              evaluation rate, 10 patterns
    /usr/bin/python3 bench/bench_density.py --packing    mesh a set of shapes with mesh_shape,
                                                         fit c_v, c_s, c_e (core.nodecount)
    /usr/bin/python3 bench/bench_density.py --predict    predicted vs meshed node counts
    /usr/bin/python3 bench/bench_density.py --target N [N ...]   scale_for_target + mesh_shape
                                                         on the plate with a hole and a
                                                         bracket (500000 takes many minutes)

Figures are printed, never asserted.
"""
import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _provenance import table  # noqa: E402

from freecad_fuzzymesh.core import patterns as cp          # noqa: E402
from freecad_fuzzymesh.core.density import SpacingField    # noqa: E402
from freecad_fuzzymesh.core import nodecount               # noqa: E402


def ten_patterns():
    pats = [cp.UniformCore(4.0)]
    for i in range(3):
        pats.append(cp.HoleCore(cp.Circle((20 + 30 * i, 20, 5), (0, 0, 1), 4, 5), 0.5, 12))
    for i in range(2):
        pats.append(cp.CrackTipCore(cp.Point((10 + 40 * i, 5, 5)), 0.3, 8))
    pats.append(cp.GradedCore(cp.Segment((0, 0, 0), (100, 0, 0)), 1.0, 5, kind="edge"))
    pats.append(cp.GradedCore(cp.Box((30, 10, 0), (50, 30, 10)), 1.5, 0, kind="region"))
    pats.append(cp.GradedCore(cp.Sphere((80, 30, 5), 4), 1.0, 3, kind="region"))
    pats.append(cp.GradedCore(cp.Point((100, 40, 10)), 0.5, 10, kind="corner"))
    return pats


def bench_rate(n=2_000_000, repeat=5):
    rng = np.random.default_rng(1)
    P = rng.random((n, 3)) * [100.0, 40.0, 10.0]
    field = SpacingField(ten_patterns())
    print(table("Spacing-field evaluation rate"))
    print("spacing-field evaluation, %d patterns, %d points in a 100 x 40 x 10 box"
          % (len(field.patterns), n))
    for name, f in (("max-membership", field), ("with gradation 1.3", field.graded(1.3))):
        f.spacing(P[:1000])
        best = cpu = np.inf
        for _ in range(repeat):
            t, c = time.perf_counter(), time.process_time()
            f.spacing(P)
            best = min(best, time.perf_counter() - t)
            cpu = min(cpu, time.process_time() - c)
        print("  %-22s %6.2f M points/s wall, %6.2f M points/s of CPU time (best of %d)"
              % (name, n / best * 1e-6, n / cpu * 1e-6, repeat))
    # the mesher's candidates come bucket by bucket: the same points in x order
    S = P[np.argsort(P[:, 0], kind="stable")]
    for name, f in (("x-ordered points", field), ("x-ordered, graded", field.graded(1.3))):
        c = time.process_time()
        f.spacing(S)
        print("  %-22s %6.2f M points/s of CPU time" % (name, n / (time.process_time() - c) * 1e-6))
    X = field.explicit_nodes()
    t = time.perf_counter()
    X = field.explicit_nodes()
    print("  explicit layout nodes  %d kept in %.3f s" % (len(X), time.perf_counter() - t))
    # patterns on curved anchors cost more per point in their zone
    t_ = np.linspace(0, np.pi, 101)
    arc = cp.Polyline(np.column_stack([50 + 40 * np.cos(t_), 20 + 15 * np.sin(t_),
                                       np.full_like(t_, 5.0)]))
    x, y = np.meshgrid(np.arange(0.25, 100, 0.5), np.arange(0.25, 40, 0.5))
    top = cp.SampledFace(np.column_stack([x.ravel(), y.ravel(), np.full(x.size, 10.0)]),
                         np.tile([0.0, 0.0, 1.0], (x.size, 1)), radii=np.full(x.size, 0.36))
    Q = P[: n // 4]
    for name, pat in (("a 100-segment arc edge", cp.GradedCore(arc, 0.5, 5.0, kind="edge")),
                      ("a sampled face (16000)", cp.GradedCore(top, 0.5, 3.0, kind="face"))):
        f = SpacingField([cp.UniformCore(4.0), pat])
        f.spacing(Q[:1000])
        c = time.process_time()
        f.spacing(Q)
        print("  one pattern on %-22s %6.2f M points/s of CPU time"
              % (name, len(Q) / (time.process_time() - c) * 1e-6))


# --------------------------------------------------------------------------- FreeCAD parts

def _freecad():
    sys.path.append("/usr/lib/freecad/lib")
    import FreeCAD
    import Part
    return FreeCAD, Part


def plate_with_hole():
    FreeCAD, Part = _freecad()
    return Part.makeBox(100, 40, 10).cut(Part.makeCylinder(5, 10, FreeCAD.Vector(50, 20, 0)))


def bracket():
    FreeCAD, Part = _freecad()
    s = Part.makeBox(80, 50, 8).fuse(Part.makeBox(8, 50, 40))
    for x, y in ((25, 15), (25, 35), (55, 15), (55, 35)):
        s = s.cut(Part.makeCylinder(4, 8, FreeCAD.Vector(x, y, 0)))
    s = s.cut(Part.makeCylinder(5, 8, FreeCAD.Vector(0, 25, 25), FreeCAD.Vector(1, 0, 0)))
    return s.removeSplitter()


def hole_faces(shape):
    _, Part = _freecad()
    return [f for f in shape.Faces if isinstance(f.Surface, Part.Cylinder)]


def domain_samples(shape, field):
    """DomainSamples of a FreeCAD shape (FreeCAD side of what the pipeline does)."""
    from freecad_fuzzymesh.core import inout
    pts, tris = shape.tessellate(1e-3 * shape.BoundBox.DiagonalLength)
    V = np.array([[p.x, p.y, p.z] for p in pts])
    T = np.array(tris, dtype=np.int32)
    bb = shape.BoundBox
    edges = [np.array([[p.x, p.y, p.z] for p in e.discretize(Number=max(8, int(e.Length)))])
             for e in shape.Edges if not e.Degenerated]
    return nodecount.DomainSamples.build(
        field, bbox=((bb.XMin, bb.YMin, bb.ZMin), (bb.XMax, bb.YMax, bb.ZMax)),
        inside=lambda P: inout.inside(V, T, P), surface=(V, T), edges=edges,
        n_vertices=len(shape.Vertexes))


def cases():
    """(name, shape, patterns): uniform fields first, then graded ones."""
    import freecad_fuzzymesh as fm
    FreeCAD, Part = _freecad()
    plate = plate_with_hole()
    br = bracket()
    yield "box 40^3, h 4", Part.makeBox(40, 40, 40), [fm.Uniform(4.0)]
    yield "box 60x30x20, h 2.5", Part.makeBox(60, 30, 20), [fm.Uniform(2.5)]
    yield "cylinder r15 l40, h 3", Part.makeCylinder(15, 40), [fm.Uniform(3.0)]
    yield "plate, h 3", plate, [fm.Uniform(3.0)]
    yield "plate, h 2", plate, [fm.Uniform(2.0)]
    yield "bracket, h 3", br, [fm.Uniform(3.0)]
    yield "plate, Hole 1/12 on 4", plate, [fm.Uniform(4.0),
                                           fm.Hole(hole_faces(plate)[0], 1.0, 12.0)]
    yield "plate, Hole 0.5/15 on 4", plate, [fm.Uniform(4.0),
                                             fm.Hole(hole_faces(plate)[0], 0.5, 15.0)]
    yield "plate, Hole 1/12 on 4, no rings", plate, [
        fm.Uniform(4.0), fm.Hole(hole_faces(plate)[0], 1.0, 12.0, rings=False)]
    yield "box 60x30x20, CrackTip 0.5/8 on 4", Part.makeBox(60, 30, 20), [
        fm.Uniform(4.0), fm.CrackTip((30, 15, 10), 0.5, 8.0)]
    yield "bracket, 5 Holes 1/8 on 4", br, [fm.Uniform(4.0)] + [
        fm.Hole(f, 1.0, 8.0) for f in hole_faces(br)]
    yield "box 60x30x20, Corner 0.6/10 on 4", Part.makeBox(60, 30, 20), [
        fm.Uniform(4.0), fm.Corner((0, 0, 20), 0.6, 10.0)]
    yield "box 60x30x20, Region 1.5 + edge, graded", Part.makeBox(60, 30, 20), [
        fm.Uniform(4.0), fm.Region(FreeCAD.BoundBox(20, 5, 0, 40, 25, 20), 1.5, 3.0),
        fm.EdgeRefinement([[0, 0, 20], [60, 0, 20]], 1.0, 4.0)]


def measure(case_list, gradation=None):
    import freecad_fuzzymesh as fm
    from freecad_fuzzymesh.core.density import SpacingField as SF
    rows = []
    for name, shape, pats in case_list:
        field = SF([p.to_core() for p in pats])
        t = time.perf_counter()
        m = fm.mesh_shape(shape, pats, kind="solid", smoothing=0)
        tm = time.perf_counter() - t
        smp = domain_samples(shape, field)
        iv, ivl, i_s, ie = smp.split_integrals(field)
        st = m.stats
        rows.append(dict(name=name, nodes=len(m.nodes), n_vertices=len(shape.Vertexes),
                         Iv=iv, Ivl=ivl, Is=i_s, Ie=ie, volume=st.get("nodes_volume"),
                         layout=st.get("nodes_layout", 0),
                         face=st.get("nodes_face"), edge=st.get("nodes_edge"), t=tm,
                         uniform=field.min_spacing() == field.max_spacing(), field=field,
                         samples=smp))
        print("  %-40s nodes %7d (vol %6d of which layout %5d, face %6d edge %5d)  Iv %8.0f "
              "Ivl %7.0f Is %7.0f Ie %5.0f  %.1f s"
              % (name, rows[-1]["nodes"], rows[-1]["volume"], rows[-1]["layout"],
                 rows[-1]["face"], rows[-1]["edge"], iv, ivl, i_s, ie, tm), flush=True)
    return rows


def bench_packing():
    print(table("Packing constants of the node generator (order-1 meshes, no smoothing)"))
    rows = measure(list(cases()))
    fitted = {}
    for group in ("uniform", "graded"):
        sub = [r for r in rows if r["uniform"] == (group == "uniform")]
        c, res = nodecount.fit_packing(sub)
        fitted[group] = {k: round(v, 4) for k, v in c.items()}
        print("%s fields: c_v = %.4f  c_s = %.4f  c_e = %.4f"
              % (group, c["volume"], c["surface"], c["edge"]))
        for r, e in zip(sub, res):
            print("  %-40s fit residual %+.2f %%   volume/(Iv+Ivl) %.3f  face/Is %.3f  "
                  "edge/Ie %.3f" % (r["name"], 100 * e, r["volume"] / (r["Iv"] + r["Ivl"]),
                                    r["face"] / r["Is"], r["edge"] / r["Ie"]))
    print("PACKING = %r" % fitted)
    print("(c_layout multiplies the part of Iv where a pattern with an explicit layout wins)")


def bench_predict():
    print(table("Predicted (core.nodecount.PACKING) vs meshed node counts"))
    rows = measure(list(cases()))
    for r in rows:
        pred = nodecount.predict(r["field"], r["samples"])
        print("  %-40s predicted %8.0f  meshed %7d  error %+.1f %%"
              % (r["name"], pred, r["nodes"], 100 * (pred / r["nodes"] - 1)))


def bench_target(targets):
    import freecad_fuzzymesh as fm
    print(table("One-shot node-count control: scale_for_target, then one mesh_shape"))
    from freecad_fuzzymesh.core.density import SpacingField as SF
    for name, shape, pats in (("plate with a hole", plate_with_hole(), None),
                              ("bracket", bracket(), None)):
        holes = hole_faces(shape)
        pats = [fm.Uniform(4.0)] + [fm.Hole(f, 0.8, 10.0) for f in holes]
        field = SF([p.to_core() for p in pats])
        smp = domain_samples(shape, field)
        for target in targets:
            t = time.perf_counter()
            s = nodecount.scale_for_target(field, target, smp)
            scaled = [_scaled_pattern(p, s) for p in pats]
            # the memory gate (nodebudget) stays on, with room for the largest targets
            from freecad_fuzzymesh import mesher
            m = mesher.mesh_shape(shape, scaled, kind="solid", smoothing=0,
                                  max_nodes=max(20_000_000, int(50 * target)))
            print("  %-18s target %7d  scale %.3f  meshed %7d  error %+.1f %%  (%.0f s)"
                  % (name, target, s, len(m.nodes), 100 * (len(m.nodes) / target - 1),
                     time.perf_counter() - t), flush=True)


def _scaled_pattern(p, s):
    """The same pattern with every spacing times s (extents unchanged)."""
    from freecad_fuzzymesh.patterns import pattern_from_dict
    d = p.to_dict()
    d["spacing"] *= s
    if d.get("outer_spacing") is not None:
        d["outer_spacing"] *= s
    return pattern_from_dict(d)


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--packing", action="store_true")
    ap.add_argument("--predict", action="store_true")
    ap.add_argument("--target", type=int, nargs="*")
    a = ap.parse_args()
    if a.packing:
        bench_packing()
    elif a.predict:
        bench_predict()
    elif a.target:
        bench_target(a.target)
    else:
        bench_rate()
