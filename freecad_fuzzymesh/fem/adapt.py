# SPDX-License-Identifier: LGPL-2.1-or-later
"""The adaptive loop: solve, estimate, re-mesh with the result pattern, solve again.

    step 0   the mesh object's mesh (meshed first if it has none) and its result (solved
             unless the analysis already holds a result of this very mesh)
    step k   estimate (ZZ, ``fem.estimate``) -> stop when the relative error is at most
             ``target_error``, or the quantity of interest changed by at most
             ``quantity_tol`` (relative) since the last step, or after ``max_steps``
             re-meshings -> else a ``ResultRefinement`` from the estimate joins the user's
             patterns (replacing the previous result pattern), the part is meshed again
             and solved again

The loop is written once, as a generator of tasks (:class:`Compute`: pure computation that
may run in a worker thread; :class:`Solve`: a CalculiX process to wait for or poll), and
does all document work itself between them, so the headless driver (:func:`adapt`) and the
GUI's (``gui.adaptjob``) share it.  A cancelled or failed step leaves the document as it was
after the last solved step: the mesh object keeps that mesh, the analysis that result, the
mesh's result pattern that estimate.

The history has one row per solved mesh: step, nodes, elements, DOFs (3 per node), the
estimated relative error, the quantity, and the times of meshing, solving, estimating and
building the field (``t_field``: the pattern's spacing and point location; ``t_field_eval``:
its evaluation while meshing, part of ``t_mesh``).
"""
import time

import numpy as np

from ..errors import CancelledError, FuzzyMeshError, InputError
from .. import resultpattern as rp

QUANTITIES = ("max_von_mises", "max_displacement")


class Compute:
    """A computation ``fn(progress)`` that touches no document object."""

    def __init__(self, fn, text):
        self.fn, self.text = fn, text


class Solve:
    """A prepared CalculiX job (``fem.analysis.CcxJob``) to start and wait for."""

    def __init__(self, job, text):
        self.job, self.text = job, text


class AdaptHistory(list):
    """The rows of the loop (dicts), with ``converged``, ``reason`` and ``cancelled``."""

    converged = False
    reason = ""
    cancelled = False

    def table(self):
        """The history as a plain text table."""
        lines = ["step  nodes     DOFs  elements  error %   quantity     mesh s  solve s  "
                 "estimate s  field s"]
        for r in self:
            q = "-" if r["quantity"] is None else "%.6g" % r["quantity"]
            lines.append("%4d %6d %8d %9d %8.3f %10s %9.2f %8.2f %11.2f %8.2f"
                         % (r["step"], r["nodes"], r["dofs"], r["elements"], 100 * r["error"],
                            q, r["t_mesh"], r["t_solve"], r["t_estimate"],
                            r["t_field"] + r["t_field_eval"]))
        lines.append(self.reason)
        return "\n".join(lines)


def quantity_function(quantity):
    """A function (result, mesh) -> float for a quantity spec (see :func:`adapt`)."""
    if quantity is None:
        return None
    if callable(quantity):
        return quantity
    if quantity == "max_von_mises":
        return lambda result, mesh: float(max(result.vonMises))
    if quantity == "max_displacement":
        return lambda result, mesh: float(max(result.DisplacementLengths))
    if isinstance(quantity, (tuple, list)) and len(quantity) == 2 and quantity[0] == "displacement":
        try:
            point = np.array([float(v) for v in quantity[1]], dtype=np.float64)
        except (TypeError, ValueError):
            point = np.zeros(0)
        if point.shape != (3,):
            raise InputError("a displacement quantity is ('displacement', (x, y, z)), got %r"
                             % (quantity,))

        def at_point(result, mesh):
            from ..core.locate import TetLocator
            from .estimate import displacements
            U = displacements(result, mesh)
            loc = TetLocator(mesh.nodes, mesh.corner_elements())
            elem, lam, inside = loc.locate(point[None])
            u = np.einsum("k,kc->c", lam[0], U[mesh.corner_elements()[elem[0]]])
            return float(np.linalg.norm(u))
        return at_point
    raise InputError("unknown quantity %r: give 'max_von_mises', 'max_displacement', "
                     "('displacement', (x, y, z)) or a function (result, mesh) -> number"
                     % (quantity,))


class AdaptiveLoop:
    """The loop's state and its generator of tasks (see the module docstring)."""

    def __init__(self, analysis, mesh_obj=None, target_error=0.05, max_steps=6, quantity=None,
                 quantity_tol=0.01, max_ratio=3.0, gradation=1.3, min_spacing=None,
                 max_spacing=None, recovery="spr"):
        from .estimate import mesh_object_of, material_values, _shell_reason
        self.analysis = analysis
        self.obj = mesh_object_of(analysis, mesh_obj)
        if self.obj.MeshKind != "Solid":
            raise InputError(_shell_reason(self.obj.Label))
        material_values(analysis)                         # no material: an InputError now
        if int(max_steps) < 0:
            raise InputError("max_steps must be >= 0, got %r" % (max_steps,))
        try:
            quantity_tol = float(quantity_tol)
        except (TypeError, ValueError):
            quantity_tol = -1.0
        if not quantity_tol > 0:
            raise InputError("quantity_tol is a relative change > 0 (0.01 = 1 %)")
        if max_spacing is None:
            max_spacing = float(self.obj.BaseSpacing.getValueAs("mm"))
        self.params = dict(target_error=target_error, max_ratio=max_ratio, gradation=gradation,
                           min_spacing=min_spacing, max_spacing=max_spacing)
        rp._check_params(**self.params)
        self.target_error = float(target_error)
        self.max_steps = int(max_steps)
        self.quantity = quantity_function(quantity)
        self.quantity_tol = quantity_tol
        self.recovery = recovery
        self.history = AdaptHistory()
        self.step = 0
        self.stage = ""
        self.fraction = 0.0
        self.estimate = None
        self.result = None

    # ------------------------------------------------------------------ helpers
    def _progress(self, within, text):
        n = self.max_steps + 1
        self.fraction = min(1.0, (self.step + within) / n)
        self.stage = "step %d: %s" % (self.step, text)

    def _result_children(self):
        from ..app.patternobject import is_pattern
        return [o for o in (getattr(self.obj, "Group", []) or [])
                if is_pattern(o) and o.PatternType == rp.NAME]

    def _job(self, pattern):
        """What a meshing run needs, with *pattern* in place of the result patterns."""
        from ..app import meshobject as mo
        from .. import patterns as pat
        import json
        shape, _, settings = mo.prepare_run(self.obj)
        pats = [pat.Uniform(spacing=float(self.obj.BaseSpacing.getValueAs("mm")))]
        pats += [pat.pattern_from_dict(d) for d in json.loads(self.obj.PatternsData or "[]")]
        skip = set(o.Name for o in self._result_children())
        for child in getattr(self.obj, "Group", []) or []:
            to_pattern = getattr(getattr(child, "Proxy", None), "to_pattern", None)
            if to_pattern is not None and child.Name not in skip:
                pats.append(to_pattern(child))
        if pattern is not None:
            pats.append(pattern)
        return shape, pats, settings

    def _apply(self, mesh):
        from ..app import meshobject as mo
        mo.apply_mesh(self.obj, mesh)
        self._quiet()

    def _quiet(self):
        """The stored mesh is up to date: a recompute (CalculiX's result import runs one)
        must not mesh again."""
        self.obj.purgeTouched()
        for p in getattr(self.obj, "Group", []) or []:
            p.purgeTouched()

    def _store_pattern(self, pattern):
        """The result pattern child of the mesh object: made, or given the new estimate.
        Returns what is needed to undo it."""
        from ..app import patternobject as po
        kids = self._result_children()
        if kids:
            old = po.to_pattern(kids[0])
            po.write_pattern(kids[0], pattern)
            undo = ("restore", kids[0], old)
        else:
            obj = po.make_pattern(self.obj.Document, self.obj, rp.NAME, source=pattern,
                                  name="ResultRefinement")
            undo = ("remove", obj, None)
        self._quiet()
        return undo

    def _undo_pattern(self, undo):
        if undo is None:
            return
        how, obj, old = undo
        if how == "restore":
            from ..app import patternobject as po
            po.write_pattern(obj, old)
        else:
            self.obj.Group = [o for o in self.obj.Group if o != obj]
            obj.Document.removeObject(obj.Name)
        self._quiet()

    def _current_result(self):
        """A result of the analysis on the mesh object's current mesh, or None."""
        from . import estimate as fe
        for r in reversed([r for r in fe.results_of(self.analysis)
                           if "DisplacementVectors" in r.PropertiesList]):
            try:
                fe.displacements(r, fe.mesh_of(self.obj), self.obj.Label)
                return r
            except InputError:
                continue
        return None

    def _record(self, est, times):
        q = None
        if self.quantity is not None:
            q = float(self.quantity(self.result, est.mesh))
        mesh = est.mesh
        row = dict(step=self.step, nodes=len(mesh.nodes), elements=len(mesh.elements),
                   dofs=3 * len(mesh.nodes), error=float(est.relative), quantity=q,
                   error_norm=est.error_norm, energy_norm=est.energy_norm,
                   element_type=mesh.element_type, t_mesh=0.0, t_solve=0.0, t_estimate=0.0,
                   t_field=0.0, t_field_eval=0.0)
        row.update(times)
        self.history.append(row)
        return row

    def _converged(self, row):
        if row["error"] <= self.target_error:
            return "converged: estimated error %.3g %% <= %.3g %%" % (
                100 * row["error"], 100 * self.target_error)
        if self.quantity is not None and len(self.history) >= 2:
            q0, q1 = self.history[-2]["quantity"], row["quantity"]
            change = abs(q1 - q0) / max(abs(q1), 1e-300)
            if change <= self.quantity_tol:
                return "converged: the quantity changed by %.3g %% <= %.3g %%" % (
                    100 * change, 100 * self.quantity_tol)
        return None

    # ------------------------------------------------------------------ the loop
    def tasks(self):
        """The generator of tasks; the driver sends back each task's outcome."""
        from ..app import meshobject as mo
        from .analysis import CcxJob, remove_results
        from . import estimate as fe
        times = {}
        # step 0: the mesh and a result on it
        if self.obj.FemMesh.NodeCount == 0:
            self._progress(0.0, "meshing")
            job = mo.prepare_run(self.obj)
            t = time.perf_counter()
            mesh = yield Compute(lambda progress: mo.run_prepared(job, progress), "meshing")
            times["t_mesh"] = time.perf_counter() - t
            self._apply(mesh)
        self.result = self._current_result()
        if self.result is None:
            self._progress(0.5, "solving")
            ccx = CcxJob(self.analysis).prepare()
            yield Solve(ccx, "solving")
            self.result = ccx.finish()
            times["t_solve"] = ccx.seconds
            remove_results(self.analysis, keep=[self.result])
        while True:
            self._progress(0.9, "estimating")
            t = time.perf_counter()
            inputs = fe.estimate_inputs(self.analysis, self.obj, self.result)
            recovery = self.recovery
            self.estimate = yield Compute(
                lambda progress: fe.estimate_from_inputs(inputs, recovery), "estimating")
            times["t_estimate"] = time.perf_counter() - t
            row = self._record(self.estimate, times)
            why = self._converged(row)
            if why is not None:
                self.history.converged, self.history.reason = True, why
                return
            if self.step >= self.max_steps:
                self.history.reason = ("stopped after %d re-meshing steps: estimated error "
                                       "%.3g %% (target %.3g %%)"
                                       % (self.max_steps, 100 * row["error"],
                                          100 * self.target_error))
                return
            self.step += 1
            times = {}
            # the new field and mesh, in memory first
            self._progress(0.0, "result pattern")
            pattern = rp.ResultRefinement(self.estimate, **self.params)
            job = self._job(pattern)
            self._progress(0.05, "meshing")
            mesh, t_field, t_mesh, t_eval = yield Compute(
                lambda progress: _field_and_mesh(pattern, job, progress), "meshing")
            times.update(t_field=t_field, t_mesh=t_mesh, t_field_eval=t_eval)
            # into the document; solved; undone if the solve does not end well
            prev_mesh = fe.mesh_of(self.obj)
            prev_result = self.result
            undo = self._store_pattern(pattern)
            self._apply(mesh)
            ccx = None
            try:
                self._progress(0.5, "solving")
                ccx = CcxJob(self.analysis).prepare()
                yield Solve(ccx, "solving")
                result = ccx.finish()
            except BaseException:
                if ccx is not None:
                    ccx.kill()
                remove_results(self.analysis, keep=[prev_result])
                self._undo_pattern(undo)
                self._apply(prev_mesh)
                raise
            times["t_solve"] = ccx.seconds
            self.result = result
            remove_results(self.analysis, keep=[result])


def _field_and_mesh(pattern, job, progress):
    """The result pattern's field (its spacing and point location: t_field), then the mesh
    (t_mesh, of which t_field_eval answering the mesher's points)."""
    from ..app import meshobject as mo
    t = time.perf_counter()
    core = pattern.to_core()
    core.locator
    t_field = time.perf_counter() - t
    eval0 = core.seconds
    t = time.perf_counter()
    mesh = mo.run_prepared(job, progress)
    return mesh, t_field, time.perf_counter() - t, core.seconds - eval0


def run(loop, progress=None, poll=0.1):
    """Drive *loop* in this thread; *progress(fraction, text)* returning False cancels (the
    loop ends with the last solved step kept, ``history.cancelled`` set)."""
    def report():
        if progress is not None and progress(loop.fraction, loop.stage) is False:
            raise CancelledError("adaptive loop cancelled during %s" % loop.stage)

    def mesh_progress(fraction, text):
        if progress is None:
            return True
        return progress(loop.fraction, "%s: %s" % (loop.stage, text)) is not False

    gen = loop.tasks()
    send = None
    try:
        while True:
            try:
                task = gen.send(send)
            except StopIteration:
                break
            send = None
            try:
                report()
                if isinstance(task, Compute):
                    send = task.fn(mesh_progress)
                else:
                    task.job.start()
                    while not task.job.poll():
                        report()
                        time.sleep(poll)
            except CancelledError as exc:
                if isinstance(task, Solve):
                    task.job.kill()
                try:
                    gen.throw(exc)
                except (CancelledError, StopIteration):
                    pass
                loop.history.cancelled = True
                loop.history.reason = "cancelled during %s; the last solved mesh and result " \
                                      "are kept" % loop.stage
                return loop.history
            except FuzzyMeshError as exc:
                if isinstance(task, Solve):
                    task.job.kill()
                gen.throw(exc)
    finally:
        gen.close()
    return loop.history


def adapt(analysis, mesh_obj=None, target_error=0.05, max_steps=6, quantity=None,
          quantity_tol=0.01, progress=None, max_ratio=3.0, gradation=1.3, min_spacing=None,
          max_spacing=None, recovery="spr"):
    """Solve, estimate, re-mesh and solve again until the estimated relative error (energy
    norm) is at most *target_error* or the *quantity* changed by at most *quantity_tol*
    between two steps, for at most *max_steps* re-meshings; returns the history.

    quantity     None, "max_von_mises", "max_displacement", ("displacement", (x, y, z)) (the
                 displacement magnitude at a point, mm) or a function (result, mesh) -> float
    progress     callable(fraction, text); returning False cancels: the last solved mesh and
                 result are kept and the history says so (``history.cancelled``)
    max_ratio, gradation, min_spacing, max_spacing   the result pattern's parameters
                 (``fm.ResultRefinement``); max_spacing defaults to the mesh object's base
                 spacing, so the loop coarsens no further than the base the user chose
    """
    loop = AdaptiveLoop(analysis, mesh_obj, target_error, max_steps, quantity, quantity_tol,
                        max_ratio, gradation, min_spacing, max_spacing, recovery)
    return run(loop, progress)
