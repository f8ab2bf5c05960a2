# SPDX-License-Identifier: LGPL-2.1-or-later
"""Bulk geometry evaluation against FreeCAD itself, on real STEP parts and generated shapes.

For every face, edge and p-curve: points within 1e-9 of the model size, first derivatives
within 1e-7 relative to the largest derivative on the entity, outward normals, p-curves
against ``curveOnSurface``, the round trip parameters(points(UV)) == UV (mod periods), and
the projection of points off the surface against ``Surface.parameter``.  The corpus run
also counts the entities that fall back to per-point FreeCAD calls, by type: there must be
none.
"""
import collections
import glob
import math
import os
import pickle

import numpy as np
import pytest

import FreeCAD
import Part

from freecad_fuzzymesh.cad.geomeval import CurveEval, SurfaceEval
from freecad_fuzzymesh.core import geomkernels as gk

V = FreeCAD.Vector
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

POINT_TOL = 1e-9        # of the model size
DERIV_TOL = 1e-7        # relative to the largest derivative on the entity
NORMAL_TOL = 1e-7       # unit normals
# fractions of a parameter range: irregular, so that samples do not sit on B-spline knots
FRACTIONS = np.array([0.0, 0.0173, 0.1219, 0.2377, 0.3561, 0.4813, 0.6029, 0.7247, 0.8491,
                      0.9637, 1.0])


def corpus_dir():
    """$FUZZYMESH_CORPUS when set, else ../shared/corpus/step beside the repository, else
    /work/shared/corpus/step; None when that folder holds no .step file."""
    env = os.environ.get("FUZZYMESH_CORPUS")
    paths = [env] if env else [os.path.join(os.path.dirname(ROOT), "shared", "corpus", "step"),
                               "/work/shared/corpus/step"]
    for path in paths:
        if path and os.path.isdir(path) and glob.glob(os.path.join(path, "*.step")):
            return path
    return None


_cache = {}


def corpus_solids():
    """[(file name, solid index, solid)] of every STEP file of the corpus (read once)."""
    if "corpus" not in _cache:
        path = corpus_dir()
        if path is None:
            pytest.fail("no STEP corpus found (FUZZYMESH_CORPUS=%r): set FUZZYMESH_CORPUS to "
                        "the folder of the corpus' .step files, or put it at "
                        "../shared/corpus/step beside the repository"
                        % os.environ.get("FUZZYMESH_CORPUS"))
        out = []
        for fn in sorted(glob.glob(os.path.join(path, "*.step"))):
            shape = Part.read(fn)
            for si, solid in enumerate(shape.Solids or [shape]):
                out.append((os.path.basename(fn), si, solid))
        _cache["corpus"] = out
    return _cache["corpus"]


def _spline(pts, periodic=False):
    c = Part.BSplineCurve()
    c.interpolate([V(*p) for p in pts], PeriodicFlag=periodic)
    return c


def generated_shapes():
    """The hard cases built here: name -> shape."""
    if "generated" in _cache:
        return _cache["generated"]
    out = {}
    out["box"] = Part.makeBox(10, 20, 30)
    out["cylinder"] = Part.makeCylinder(3, 8)
    out["cone_apex"] = Part.makeCone(0, 4, 6)
    out["cone"] = Part.makeCone(2, 5, 7, V(1, 2, 3), V(0, 1, 1))
    out["sphere"] = Part.makeSphere(5)
    out["torus"] = Part.makeTorus(10, 2)
    placed = Part.makeCylinder(2, 5).fuse(Part.makeBox(3, 3, 3)).fuse(Part.makeSphere(1.5, V(3, 3, 3)))
    placed.Placement = FreeCAD.Placement(V(10, -20, 5), FreeCAD.Rotation(V(1, 2, 3), 40))
    out["placed"] = placed
    sections = []
    for z, s in ((0, 1.0), (5, 1.4), (10, 0.8)):
        pts = [(s * 4 * math.cos(a), s * 2 * math.sin(a) + 0.3 * math.sin(3 * a), z)
               for a in [2 * math.pi * i / 8 for i in range(8)]]
        sections.append(Part.Wire(_spline(pts, True).toShape()))
    out["loft"] = Part.makeLoft(sections, True, False)
    top = [f for f in out["loft"].Faces if type(f.Surface).__name__ == "Plane"][:1]
    out["thickness"] = out["loft"].makeThickness(top, -0.3, 1e-4)
    edge = _spline([(0, 0, 0), (3, 1, 0), (6, -1, 0), (9, 0.5, 0)]).toShape()
    wire = Part.Wire([edge, Part.makeLine(V(9, 0.5, 0), V(9, 4, 0)),
                      Part.makeLine(V(9, 4, 0), V(0, 4, 0)), Part.makeLine(V(0, 4, 0), V(0, 0, 0))])
    out["extrusion"] = Part.Face(wire).extrude(V(0.5, 0.2, 6))
    prof = _spline([(2, 0, 0), (3, 0, 2), (2.5, 0, 4), (1, 0, 6)]).toShape()
    wire = Part.Wire([prof, Part.makeLine(V(1, 0, 6), V(0, 0, 6)), Part.makeLine(V(0, 0, 6), V(0, 0, 0)),
                      Part.makeLine(V(0, 0, 0), V(2, 0, 0))])
    out["revolution"] = Part.Face(wire).revolve(V(0, 0, 0), V(0, 0, 1), 360)
    out["revolution_part"] = Part.Face(wire).revolve(V(0, 0, 0), V(0, 0, 1), 130)
    out["ellipse"] = Part.Face(Part.Wire(Part.Ellipse(V(0, 0, 0), 6, 3).toShape())).extrude(V(0, 0, 4))
    box = Part.makeBox(10, 10, 10)
    out["fillet"] = box.makeFillet(2, box.Edges)
    out["offset"] = Part.makeSphere(4).cut(Part.makeBox(10, 10, 10)).makeOffsetShape(0.5, 1e-5)
    bz = Part.BezierSurface()
    bz.increase(3, 2)
    for i in range(4):
        for j in range(3):
            bz.setPole(i + 1, j + 1, V(i, j, 0.3 * math.sin(i + j)))
            bz.setWeight(i + 1, j + 1, 1.0 + 0.2 * ((i + j) % 2))
    out["bezier"] = bz.toShape()
    out["trimmed"] = Part.RectangularTrimmedSurface(Part.Cylinder(), 0.5, 2.0, -1, 3).toShape()
    per = Part.BSplineSurface()
    per.buildFromPolesMultsKnots(
        [[V(4 * math.cos(a) * (1 + 0.1 * j), 4 * math.sin(a), 2.0 * j) for j in range(4)]
         for a in [2 * math.pi * i / 7 for i in range(7)]],
        [1] * 8, [4, 4], [i / 7.0 for i in range(8)], [0.0, 1.0], True, False, 3, 3)
    out["periodic_bspline"] = per.toShape()
    hole = Part.makeBox(20, 20, 5).cut(Part.makeCylinder(4, 5, V(10, 10, 0)))
    hole.Placement = FreeCAD.Placement(V(0, 0, 0), FreeCAD.Rotation(V(0, 0, 1), 200))
    out["hole_rotated"] = hole
    hyp = Part.Hyperbola(V(0, 0, 0), 3, 2)
    par = Part.Parabola()
    par.Focal = 2.0
    off = Part.OffsetCurve(_spline([(0, 0, 0), (2, 1, 0), (4, 0, 0)]), 0.5, V(0, 0, 1))
    out["conics"] = Part.Compound([Part.Edge(hyp, -1.0, 1.2), Part.Edge(par, -2.0, 3.0),
                                   Part.Edge(off, 0.0, 1.0)])
    _cache["generated"] = out
    return out


# ------------------------------------------------------------------------ comparisons
def _vl(vectors):
    return np.array([[p.x, p.y, p.z] for p in vectors], dtype=np.float64).reshape(-1, 3)


def _vl2(vectors):
    return np.array([[p.x, p.y] for p in vectors], dtype=np.float64).reshape(-1, 2)


def _grid(rng, k=FRACTIONS):
    u0, u1, v0, v1 = rng
    return np.array([[u0 + a * (u1 - u0), v0 + b * (v1 - v0)] for a in k for b in k])


def _same_mod(a, b, period):
    d = np.abs(a - b)
    if period:
        d = np.minimum(d, np.abs(d - period * np.round(d / period)))
    return d


def check_face(face, size, tag, problems, fallbacks):
    se = SurfaceEval.of_face(face)
    if not se.exact:
        fallbacks[se.kind] += 1
    UV = _grid(face.ParameterRange, FRACTIONS[1:-1:2])
    P, Su, Sv = se.derivatives(UV)
    ref = _vl([face.valueAt(a, b) for a, b in UV.tolist()])
    d1 = [face.derivative1At(a, b) for a, b in UV.tolist()]
    rSu, rSv = _vl([d[0] for d in d1]), _vl([d[1] for d in d1])
    err_p = np.abs(P - ref).max() / size
    scale = max(np.linalg.norm(rSu, axis=1).max(), np.linalg.norm(rSv, axis=1).max(), 1e-300)
    err_d = max(np.abs(Su - rSu).max(), np.abs(Sv - rSv).max()) / scale
    N = se.normals(UV)
    rN = _vl([face.normalAt(a, b) for a, b in UV.tolist()])
    # FreeCAD's normal at a pole comes from a nearby point: compare where Su x Sv is regular
    reg = np.linalg.norm(np.cross(rSu, rSv), axis=1) > 1e-6 * scale ** 2
    err_n = np.abs(N - rN)[reg].max() if reg.any() else 0.0
    # round trip on many more parameters (ours only)
    UVr = _grid(face.ParameterRange, np.linspace(0.0, 1.0, 17))
    Pr = se.points(UVr)
    UV2 = se.parameters(Pr)
    err_r = np.linalg.norm(se.points(UV2) - Pr, axis=1).max() / size
    # parameters are those we started from (mod periods) where the surface is regular
    S2, Su2, Sv2 = se.derivatives(UVr)
    regr = (np.linalg.norm(Su2, axis=1) > 1e-6 * scale) & (np.linalg.norm(Sv2, axis=1) > 1e-6 * scale)
    u0, u1, v0, v1 = face.ParameterRange
    tol_uv = 1e-7 * max(1.0, abs(u0), abs(u1), abs(v0), abs(v1))
    inside = np.all(((UV2[:, 0] >= u0 - tol_uv) & (UV2[:, 0] <= u1 + tol_uv))[regr]) \
        if se.periodic_u else True
    pu, pv = _closure(se)
    du = _same_mod(UV2[:, 0], UVr[:, 0], pu)[regr]
    dv = _same_mod(UV2[:, 1], UVr[:, 1], pv)[regr]
    err_uv = (np.sqrt(du ** 2 * np.einsum("ij,ij->i", Su2[regr], Su2[regr]) +
                      dv ** 2 * np.einsum("ij,ij->i", Sv2[regr], Sv2[regr])).max() / size
              if regr.any() else 0.0)
    bad = []
    if err_p > POINT_TOL:
        bad.append("points %.2e" % err_p)
    if err_d > DERIV_TOL:
        bad.append("derivatives %.2e" % err_d)
    if err_n > NORMAL_TOL:
        bad.append("normals %.2e" % err_n)
    if err_r > POINT_TOL:
        bad.append("round trip %.2e" % err_r)
    if err_uv > 1e-6 and not _self_overlapping(se):
        bad.append("round-trip parameters %.2e" % err_uv)
    if not inside:
        bad.append("periodic u outside the face's branch")
    if bad:
        problems.append("%s %s: %s" % (tag, se.kind, ", ".join(bad)))
    return se


def _closure(se):
    """The periods, or for a surface closed but not periodic in a direction (a loft of
    closed sections: u = 0 and u = 1 are the same points) the width of its bounds."""
    k = se.kernel
    pu, pv = se.period_u, se.period_v
    if isinstance(k, (gk.BSplineSurface, gk.OffsetSurface)):
        b = k.bounds
        u0, u1, v0, v1 = se.range
        vs, us = v0 + (v1 - v0) * FRACTIONS[2:-2:2], u0 + (u1 - u0) * FRACTIONS[2:-2:2]
        tol = 1e-9 * se.size
        if not pu and np.isfinite(b[:2]).all() and np.allclose(
                k.points(np.full(len(vs), b[0]), vs), k.points(np.full(len(vs), b[1]), vs), atol=tol):
            pu = b[1] - b[0]
        if not pv and np.isfinite(b[2:]).all() and np.allclose(
                k.points(us, np.full(len(us), b[2])), k.points(us, np.full(len(us), b[3])), atol=tol):
            pv = b[3] - b[2]
    return pu, pv


def _self_overlapping(se):
    """A spindle torus or a closed non-periodic surface has points with two (u, v)."""
    k = se.kernel
    return isinstance(k, gk.Torus) and k.r > k.R


def check_projection(face, se, size, tag, problems, count=4):
    """Points off the face, projected: as near as FreeCAD's Surface.parameter finds."""
    UV = _grid(face.ParameterRange, FRACTIONS[[2, 5, 8]])[:count]
    P = se.points(UV)
    N = se.normals(UV)
    kmax = se.max_curvature(UV)
    off = 0.02 * np.minimum(size, 1.0 / np.maximum(kmax, 1e-300))
    X = P + N * (off * np.array([1, -1, 1, -1])[:len(P)])[:, None]
    UVo, Q = se.project(X)
    surf = face.Surface
    ref = []
    for x in X.tolist():
        u, v = surf.parameter(V(*x))
        ref.append(surf.value(u, v))
    ref = _vl(ref)
    d_ours = np.linalg.norm(Q - X, axis=1)
    d_ref = np.linalg.norm(ref - X, axis=1)
    same = np.linalg.norm(Q - ref, axis=1) <= 1e-7 * size
    ok = same | (d_ours <= d_ref + POINT_TOL * size)
    if not ok.all():
        problems.append("%s %s: projection %.2e from FreeCAD's, %.3e vs %.3e away"
                        % (tag, se.kind, np.linalg.norm(Q - ref, axis=1).max() / size,
                           d_ours.max(), d_ref.max()))


def check_edge(edge, size, tag, problems, fallbacks):
    ce = CurveEval.of_edge(edge)
    if not ce.exact:
        fallbacks[ce.kind] += 1
    t0, t1 = ce.range
    t = t0 + (t1 - t0) * FRACTIONS
    P, D = ce.derivatives(t)
    ref = _vl([edge.valueAt(x) for x in t.tolist()])
    tol = max(POINT_TOL * size, edge.Tolerance if edge.Degenerated else 0.0)
    bad = []
    if np.abs(P - ref).max() > tol:
        bad.append("points %.2e" % (np.abs(P - ref).max() / size))
    if not edge.Degenerated:
        rD = _vl([edge.derivative1At(x) for x in t.tolist()])
        err_d = np.abs(D - rD).max() / max(np.linalg.norm(rD, axis=1).max(), 1e-300)
        if err_d > DERIV_TOL:
            bad.append("derivatives %.2e" % err_d)
        tt = t0 + (t1 - t0) * np.linspace(0, 1, 101)
        Pt = ce.points(tt)
        back = ce.parameters(Pt)
        err_r = np.linalg.norm(ce.points(back) - Pt, axis=1).max() / size
        if err_r > POINT_TOL:
            bad.append("round trip %.2e" % err_r)
        L = edge.Length
        if abs(ce.length - L) > 1e-9 * max(L, 1e-300) + 1e-12 * size:
            bad.append("length %.6g vs %.6g" % (ce.length, L))
        s = L * FRACTIONS[[2, 5, 8]]
        tp = ce.parameters_at_lengths(s)
        tr = [edge.getParameterByLength(float(x)) for x in s]
        err_s = np.linalg.norm(ce.points(tp) - _vl([edge.valueAt(x) for x in tr]), axis=1).max()
        if err_s > 1e-7 * max(L, 1e-300):
            bad.append("arc-length parameters %.2e" % (err_s / L))
    if bad:
        problems.append("%s %s: %s" % (tag, ce.kind, ", ".join(bad)))
    return ce


def check_pcurves(face, se, size, tag, problems, fallbacks, inverse=False):
    for e in face.Edges:
        pcs = CurveEval.of_pcurves(face, e, surface=se)
        versions = [e, e.reversed()] if len(pcs) == 2 else [e]
        for ev, pc in zip(versions, pcs):
            if not pc.exact:
                fallbacks["p-curve " + pc.kind] += 1
            c2, t0, t1 = face.curveOnSurface(ev)
            t = t0 + (t1 - t0) * FRACTIONS
            got = pc.points(t)
            ref = _vl2([c2.value(x) for x in t.tolist()])
            span = max(1.0, np.abs(ref).max())
            err = np.abs(got - ref).max() / span
            if err > 1e-9:
                problems.append("%s p-curve %s: %.2e" % (tag, pc.kind, err))
            if inverse and not e.Degenerated:
                # the p-curve as the projection of the 3-D curve: its surface points are
                # as near the edge as those of the stored p-curve (which may be off by the
                # edge's tolerance), on the same side of a seam
                inv = CurveEval.of_inverse(face, ev, surface=se)
                C = _vl([ev.valueAt(x) for x in t.tolist()])
                gap = np.linalg.norm(se.points(inv.points(t)) - C, axis=1)
                gap_ref = np.linalg.norm(se.points(ref) - C, axis=1)
                if np.any(gap > gap_ref + POINT_TOL * size):
                    problems.append("%s inverse p-curve: %.2e from the edge, FreeCAD's %.2e"
                                    % (tag, gap.max() / size, gap_ref.max() / size))
                # in the stored p-curve's branch of periodic parameters (not a seam's)
                uv = inv.points(t)
                for col, per in ((0, se.period_u), (1, se.period_v)):
                    if per and len(pcs) == 1 and np.abs(uv[:, col] - ref[:, col]).max() > 0.25 * per:
                        problems.append("%s inverse p-curve in another branch" % tag)


def _report(problems, what):
    assert not problems, "%d %s disagree with FreeCAD:\n  %s" % (
        len(problems), what, "\n  ".join(problems[:40]))


# ------------------------------------------------------------------------ the corpus
def test_corpus_is_there():
    assert corpus_dir() is not None, (
        "no STEP corpus found: set FUZZYMESH_CORPUS to the folder of the corpus' .step files")
    assert len(corpus_solids()) >= 40


def test_corpus_faces_match_freecad():
    problems, fallbacks, kinds = [], collections.Counter(), collections.Counter()
    for fn, si, solid in corpus_solids():
        size = solid.BoundBox.DiagonalLength
        for fi, face in enumerate(solid.Faces):
            tag = "%s solid %d face %d" % (fn, si, fi + 1)
            se = check_face(face, size, tag, problems, fallbacks)
            kinds[se.kind] += 1
            check_projection(face, se, size, tag, problems, count=2 if se.kind == "BSplineSurface" else 4)
    print("\ncorpus faces by type:", dict(kinds), " falling back:", dict(fallbacks))
    _report(problems, "faces")
    assert not fallbacks, "faces evaluated by per-point FreeCAD calls: %s" % dict(fallbacks)


def test_corpus_edges_match_freecad():
    problems, fallbacks, kinds = [], collections.Counter(), collections.Counter()
    for fn, si, solid in corpus_solids():
        size = solid.BoundBox.DiagonalLength
        for ei, edge in enumerate(solid.Edges):
            ce = check_edge(edge, size, "%s solid %d edge %d" % (fn, si, ei + 1), problems, fallbacks)
            kinds[ce.kind] += 1
    print("\ncorpus edges by type:", dict(kinds), " falling back:", dict(fallbacks))
    _report(problems, "edges")
    assert not fallbacks, "edges evaluated by per-point FreeCAD calls: %s" % dict(fallbacks)


def test_corpus_pcurves_match_freecad():
    problems, fallbacks = [], collections.Counter()
    n = 0
    for fn, si, solid in corpus_solids():
        size = solid.BoundBox.DiagonalLength
        for fi, face in enumerate(solid.Faces):
            se = SurfaceEval.of_face(face)
            # the inverse p-curves on a sample of the faces (one solid in three)
            check_pcurves(face, se, size, "%s solid %d face %d" % (fn, si, fi + 1), problems,
                          fallbacks, inverse=(n % 3 == 0))
        n += 1
    print("\ncorpus p-curves falling back:", dict(fallbacks))
    _report(problems, "p-curves")
    assert not fallbacks, "p-curves evaluated by per-point FreeCAD calls: %s" % dict(fallbacks)


# ------------------------------------------------------------------------ generated shapes
@pytest.mark.parametrize("name", sorted(generated_shapes()))
def test_generated_shape_matches_freecad(name):
    shape = generated_shapes()[name]
    size = shape.BoundBox.DiagonalLength
    problems, fallbacks = [], collections.Counter()
    for fi, face in enumerate(shape.Faces):
        tag = "%s face %d" % (name, fi + 1)
        se = check_face(face, size, tag, problems, fallbacks)
        check_projection(face, se, size, tag, problems)
        check_pcurves(face, se, size, tag, problems, fallbacks, inverse=True)
    for ei, edge in enumerate(shape.Edges):
        check_edge(edge, size, "%s edge %d" % (name, ei + 1), problems, fallbacks)
    _report(problems, "entities")
    assert not fallbacks, dict(fallbacks)


def test_generated_shapes_cover_the_kernels():
    kinds = collections.Counter()
    for shape in generated_shapes().values():
        for face in shape.Faces:
            kinds[SurfaceEval.of_face(face).kernel.kind] += 1
        for edge in shape.Edges:
            kinds[CurveEval.of_edge(edge).kernel.kind] += 1
    for k in ("Plane", "Cylinder", "Cone", "Sphere", "Toroid", "BSplineSurface",
              "SurfaceOfExtrusion", "SurfaceOfRevolution", "OffsetSurface", "Line", "Circle",
              "Ellipse", "Hyperbola", "Parabola", "BSplineCurve", "OffsetCurve", "Point"):
        assert kinds[k] > 0, k


def test_step_round_trip_of_a_placed_solid(tmp_path):
    shape = generated_shapes()["placed"].fuse(Part.makeTorus(3, 0.5, V(1, 1, 6)))
    shape.Placement = FreeCAD.Placement(V(-5, 7, 2), FreeCAD.Rotation(V(0.3, 1, 0.2), 75))
    path = str(tmp_path / "placed.step")
    shape.exportStep(path)
    back = Part.read(path)
    size = back.BoundBox.DiagonalLength
    problems, fallbacks = [], collections.Counter()
    for fi, face in enumerate(back.Faces):
        se = check_face(face, size, "step face %d" % (fi + 1), problems, fallbacks)
        check_projection(face, se, size, "step face %d" % (fi + 1), problems)
        check_pcurves(face, se, size, "step face %d" % (fi + 1), problems, fallbacks)
    for ei, edge in enumerate(back.Edges):
        check_edge(edge, size, "step edge %d" % (ei + 1), problems, fallbacks)
    _report(problems, "entities")
    assert not fallbacks


# ------------------------------------------------------------------------ properties
def test_curvature_signs_and_values():
    plate = Part.makeBox(20, 20, 5).cut(Part.makeCylinder(4, 5, V(10, 10, 0)))
    for face in plate.Faces:
        if type(face.Surface).__name__ != "Cylinder":
            continue
        se = SurfaceEval.of_face(face)
        k1, k2 = se.curvatures(_grid(face.ParameterRange))
        assert np.allclose(k1, 0.0, atol=1e-12) and np.allclose(k2, -0.25, rtol=1e-12)   # a hole
    ball = SurfaceEval.of_face(Part.makeSphere(2).Faces[0])
    UV = _grid(ball.range)
    k1, k2 = ball.curvatures(UV)          # poles included
    assert np.allclose(k1, 0.5, rtol=1e-9) and np.allclose(k2, 0.5, rtol=1e-9)
    tor = Part.makeTorus(10, 2).Faces[0]
    se = SurfaceEval.of_face(tor)
    UV = _grid(se.range)
    k1, k2 = se.curvatures(UV)
    v = UV[:, 1]
    assert np.allclose(k1, 0.5, rtol=1e-12)
    assert np.allclose(k2, np.cos(v) / (10 + 2 * np.cos(v)), atol=1e-12)
    # B-splines and offsets: FreeCAD's magnitudes
    for name in ("loft", "revolution", "bezier", "thickness"):
        for face in generated_shapes()[name].Faces:
            se = SurfaceEval.of_face(face)
            if se.kind == "Plane":
                continue
            UV = _grid(face.ParameterRange, FRACTIONS[1:-1])
            k1, k2 = se.curvatures(UV)
            ref = np.array([face.curvatureAt(a, b) for a, b in UV.tolist()])
            rel = 1e-7 if se.kind != "OffsetSurface" else 1e-5
            scale = np.abs(ref).max() + 1.0 / face.BoundBox.DiagonalLength
            assert np.allclose(np.sort(np.abs([k1, k2]), axis=0).T, np.sort(np.abs(ref), axis=1),
                               atol=rel * scale), (name, se.kind)
            assert np.allclose(se.max_curvature(UV), np.abs(ref).max(axis=1), atol=rel * scale)


def test_normals_point_out_of_the_solid():
    for name in ("fillet", "hole_rotated", "placed", "loft", "cone_apex"):
        shape = generated_shapes()[name]
        for face in shape.Faces:
            se = SurfaceEval.of_face(face)
            UV = _grid(face.ParameterRange, FRACTIONS[[3, 5, 7]])
            keep = np.array([face.isPartOfDomain(a, b) for a, b in UV.tolist()])
            if not keep.any():
                continue
            P = se.points(UV[keep])
            N = se.normals(UV[keep])
            step = 1e-4 * shape.BoundBox.DiagonalLength
            outside = [not shape.isInside(V(*(p + step * n)), 1e-9, False) for p, n in zip(P, N)]
            inside = [shape.isInside(V(*(p - step * n)), 1e-9, False) for p, n in zip(P, N)]
            assert all(outside) and all(inside), (name, se.kind)


def test_poles_and_apex_have_a_normal():
    for face in (Part.makeSphere(3).Faces[0], Part.makeCone(0, 4, 6).Faces[0]):
        se = SurfaceEval.of_face(face)
        u0, u1, v0, v1 = face.ParameterRange
        UV = np.array([[0.3, v0], [2.0, v1], [1.0, v0], [5.0, v1]])
        N = se.normals(UV)
        assert np.all(np.isfinite(N)) and np.allclose(np.linalg.norm(N, axis=1), 1.0)
        ref = _vl([face.normalAt(a, b) for a, b in UV.tolist()])
        assert np.abs(N - ref).max() < 1e-6


def test_periodic_parameters_come_back_in_the_face_branch():
    # a partial cylinder whose u range is not [0, 2 pi]: rotated by 200 degrees
    shape = Part.makeCylinder(3, 5, V(0, 0, 0), V(0, 0, 1), 120)
    shape.rotate(V(0, 0, 0), V(0, 0, 1), 200)
    for face in shape.Faces:
        se = SurfaceEval.of_face(face)
        if not se.periodic_u:
            continue
        u0, u1, v0, v1 = se.range
        UV = _grid(se.range)
        back = se.parameters(se.points(UV))
        assert np.all(back[:, 0] >= u0 - 1e-9) and np.all(back[:, 0] <= u1 + 1e-9)
        assert np.allclose(back, UV, atol=1e-9)
        # shifted by whole periods on the way in: the same branch on the way out
        assert np.allclose(se.wrap(UV + [4 * math.pi, 0]), UV, atol=1e-9)
        assert np.allclose(se.unwrap(UV, UV[0] + [-6 * math.pi, 0]) + [6 * math.pi, 0], UV,
                           atol=1e-9)


def test_seam_edge_has_both_pcurves():
    face = [f for f in Part.makeCylinder(2, 5).Faces if type(f.Surface).__name__ == "Cylinder"][0]
    seam = [e for e in face.Edges if e.isSeam(face)][0]
    first, second = CurveEval.of_pcurves(face, seam)
    t = np.linspace(0, 5, 6)
    us = {round(float(first.points(t)[0, 0]), 9), round(float(second.points(t)[0, 0]), 9)}
    assert us == {0.0, round(2 * math.pi, 9)}


def test_fallback_evaluators_agree_with_numpy():
    shape = generated_shapes()["loft"]
    for face in shape.Faces:
        ours, ref = SurfaceEval.of_face(face), SurfaceEval.of_face(face, fallback=True)
        assert ours.exact and not ref.exact and ours.reason is None and ref.reason == "asked for"
        UV = _grid(face.ParameterRange, FRACTIONS[1:-1:3])
        for a, b in zip(ours.derivatives(UV), ref.derivatives(UV)):
            assert np.allclose(a, b, rtol=1e-9, atol=1e-9)
        assert np.allclose(ours.normals(UV), ref.normals(UV), atol=1e-9)
        P = ours.points(UV)
        assert np.allclose(ref.points(ref.parameters(P)), P, atol=1e-7)
    for edge in shape.Edges:
        ours, ref = CurveEval.of_edge(edge), CurveEval.of_edge(edge, fallback=True)
        t = ours.range[0] + (ours.range[1] - ours.range[0]) * FRACTIONS
        assert np.allclose(ours.points(t), ref.points(t), atol=1e-9)
        assert np.allclose(ours.derivative(t), ref.derivative(t), rtol=1e-9, atol=1e-9)
        assert np.allclose(ref.points(ref.parameters(ours.points(t))), ours.points(t), atol=1e-7)


def test_exact_evaluators_pickle_and_hold_no_freecad_object():
    shape = generated_shapes()["thickness"].fuse(generated_shapes()["fillet"])
    for face in shape.Faces:
        se = SurfaceEval.of_face(face)
        UV = _grid(face.ParameterRange, FRACTIONS[1:-1:3])
        se.parameters(se.points(UV))          # builds the seed grid too
        clone = pickle.loads(pickle.dumps(se))
        assert np.array_equal(clone.points(UV), se.points(UV))
        assert "FreeCAD" not in pickle.dumps(se).decode("latin-1")
    for edge in shape.Edges:
        ce = CurveEval.of_edge(edge)
        t = np.linspace(*ce.range, 7)
        assert np.array_equal(pickle.loads(pickle.dumps(ce)).points(t), ce.points(t))


def test_curve_objects_of_every_supported_type():
    """Geom2d curves (p-curve types, trimmed ones, a clockwise circle) and trimmed 3-D
    curves (the basis curves of extrusions and revolutions) against their own value()."""
    V2, G = FreeCAD.Base.Vector2d, Part.Geom2d
    spline2 = G.BSplineCurve2d()
    spline2.interpolate([V2(0, 0), V2(1, 2), V2(3, 1), V2(4, 3)])
    periodic2 = G.BSplineCurve2d()
    periodic2.interpolate([V2(math.cos(a), 0.5 * math.sin(a)) for a in np.linspace(0, 6, 7)],
                          PeriodicFlag=True)
    clockwise = G.Circle2d(V2(1, 2), 2.5)
    clockwise.reverse()
    bezier2 = G.BezierCurve2d()
    bezier2.setPoles([V2(0, 0), V2(1, 2), V2(3, 1)])
    parabola2 = G.Parabola2d()
    parabola2.Focal = 1.5
    parabola = Part.Parabola()
    parabola.Focal = 2.0
    bezier = Part.BezierCurve()
    bezier.setPoles([V(0, 0, 0), V(1, 2, 0), V(3, 1, 1)])
    bezier.setWeight(2, 2.0)
    curves = [G.Line2d(V2(1, 2), V2(3, -1)), G.Line2dSegment(V2(1, 2), V2(3, -1)),
              G.Circle2d(V2(1, 2), 2.5), clockwise, G.ArcOfCircle2d(G.Circle2d(V2(1, 2), 2.5), 0.3, 2),
              G.Ellipse2d(V2(0, 0), 3, 1), G.ArcOfEllipse2d(G.Ellipse2d(V2(0, 0), 3, 1), 0.5, 2.5),
              G.Hyperbola2d(V2(0, 0), 3, 1), parabola2, spline2, periodic2, bezier2,
              G.OffsetCurve2d(spline2, 0.3),
              Part.LineSegment(V(1, 2, 3), V(2, 0, 1)),
              Part.ArcOfCircle(Part.Circle(V(1, 1, 1), V(0, 1, 1), 2), 0.2, 2.0),
              Part.ArcOfEllipse(Part.Ellipse(V(0, 0, 0), 3, 1), 0.2, 2.0),
              Part.ArcOfHyperbola(Part.Hyperbola(V(0, 0, 0), 3, 1), -1, 1),
              Part.ArcOfParabola(parabola, -1, 2), bezier]
    for c in curves:
        ce = CurveEval.of_curve(c, (max(c.FirstParameter, -2.0), min(c.LastParameter, 5.0)))
        assert ce.exact
        t = ce.range[0] + (ce.range[1] - ce.range[0]) * FRACTIONS
        conv = _vl if ce.dim == 3 else _vl2
        P = ce.points(t)
        assert np.abs(P - conv([c.value(x) for x in t.tolist()])).max() < 1e-12, type(c).__name__
        if periodic2 is c:
            assert np.abs(ce.points(t + 3 * ce.period) - P).max() < 1e-12
        assert np.abs(ce.points(ce.parameters(P)) - P).max() < 1e-12, type(c).__name__


def test_empty_and_scalar_inputs():
    se = SurfaceEval.of_face(Part.makeBox(1, 1, 1).Faces[0])
    assert se.points(np.zeros((0, 2))).shape == (0, 3)
    assert se.parameters(np.zeros((0, 3))).shape == (0, 2)
    ce = CurveEval.of_edge(Part.makeCircle(2))
    assert ce.points(0.5).shape == (1, 3)
    assert ce.points([]).shape == (0, 3)
