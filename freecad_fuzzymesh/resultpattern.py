# SPDX-License-Identifier: LGPL-2.1-or-later
"""The result pattern, ``ResultRefinement``: a node pattern whose spacing comes from the
error estimate of a solved analysis.

One module and its declaration (``registry.declare``, at the end): the class of the
scripting API, its parameters (target_error, max_ratio, gradation, min_spacing,
max_spacing: keyword, kind, unit, default, document property, help), what it is placed on
("result": a static CalculiX result on a FuzzyMesh mesh, through its error estimate,
``fem.estimate.estimate_error``; no vertex, edge or face is picked), its icon
(resources/icons/FuzzyMesh_PatternResultRefinement.svg) and how its NodePattern object keeps
it.  ``to_core()`` is the numeric pattern, ``core.resultfield.ResultCore``: the new spacing
from the indicator by the a-priori rate of the element order, clipped to max_ratio, graded
to gradation, sampled on the old mesh by point location.  It is the example of a type that
is made from something other than picked geometry.

The estimate's numbers (the old mesh's corner nodes and tetrahedra, the indicator and size
of every element, the energy norm, the element order) travel with the pattern: in its dict
(``to_dict``, base64 arrays) and, in a document, in the NodePattern object's included file
``ResultData`` (``.npz``), so the pattern is saved with the document and re-applies after
the result that made it is gone.
"""
import base64
import io
import json
import os
import tempfile

import numpy as np

from .errors import InputError
from .registry import Parameter, Pattern, PatternType, Property, declare

NAME = "ResultRefinement"

PARAMETERS = (
    Parameter("target_error", "fraction", 0.05, "TargetError",
              "Relative error in the energy norm the new mesh is made for (0.05 = 5 %)"),
    Parameter("max_ratio", "ratio", 3.0, "MaxRatio",
              "Largest change of the local spacing in one step, finer or coarser"),
    Parameter("gradation", "ratio", 1.3, "GradationRatio",
              "Largest growth of the spacing from one node to the next"),
    Parameter("min_spacing", "length", None, "MinSpacing",
              "Finest spacing the pattern asks for (0: no limit)", "mm", zero_is_none=True,
              prop_default=0.0),
    Parameter("max_spacing", "length", None, "MaxSpacing",
              "Coarsest spacing the pattern asks for (0: no limit)", "mm", zero_is_none=True,
              prop_default=0.0),
)
ARRAYS = ("nodes", "tets", "indicator", "size")


def _check_params(target_error, max_ratio, gradation, min_spacing, max_spacing):
    from .core import resultfield as rf
    rf.element_ratios(np.ones(1), 1.0, 1, target_error, max_ratio)       # validates both
    rf.check_gradation(gradation)
    out = []
    for name, v in (("min_spacing", min_spacing), ("max_spacing", max_spacing)):
        if v is None or v == 0:
            out.append(None)
            continue
        try:
            v = float(v)
        except (TypeError, ValueError):
            raise InputError("%s must be a length in mm, got %r" % (name, v)) from None
        if not (np.isfinite(v) and v > 0):
            raise InputError("%s must be a positive length in mm (or None: no limit), got %r"
                             % (name, v))
        out.append(v)
    if out[0] is not None and out[1] is not None and out[0] > out[1]:
        raise InputError("min_spacing %g is larger than max_spacing %g" % tuple(out))
    return float(target_error), float(max_ratio), float(gradation), out[0], out[1]


class ResultRefinement(Pattern):
    """Node spacing from the error estimate of a solved analysis (see ``resultpattern``).

    ``source``: an error estimate (``fm.estimate_error(analysis)``), or a FEM analysis with a
    static CalculiX result on a FuzzyMesh mesh (its estimate is made here)."""

    kind = "result"
    type_name = NAME

    def __init__(self, source, target_error=0.05, max_ratio=3.0, gradation=1.3,
                 min_spacing=None, max_spacing=None):
        (self.target_error, self.max_ratio, self.gradation, self.min_spacing,
         self.max_spacing) = _check_params(target_error, max_ratio, gradation, min_spacing,
                                           max_spacing)
        if source is None:
            raise InputError("a ResultRefinement is made from a solved analysis: give the "
                             "analysis (with a static CalculiX result) or its error estimate "
                             "(fm.estimate_error(analysis))")
        if hasattr(source, "isDerivedFrom"):              # a FreeCAD analysis
            from .fem.estimate import estimate_error
            source = estimate_error(source)
        if isinstance(source, dict):
            data = source
        else:
            data = _data_of_estimate(source)
        self.data = _checked_data(data)
        self._core = None

    # ---- what the mesher uses
    def to_core(self):
        if self._core is None:
            from .core import resultfield as rf
            d = self.data
            h = rf.spacing_from_estimate(d["nodes"], d["tets"], d["indicator"], d["size"],
                                         d["energy_sq"], d["order"], self.target_error,
                                         self.max_ratio, self.gradation, self.min_spacing,
                                         self.max_spacing)
            self._core = rf.ResultCore(d["nodes"], d["tets"], h)
        return self._core

    @property
    def spacing(self):
        """The finest spacing the pattern asks for."""
        return self.to_core().min_spacing()

    @property
    def source(self):
        return self.data.get("source", "")

    def parameters(self):
        return {p.name: getattr(self, p.name) for p in PARAMETERS}

    def with_parameters(self, **kw):
        """The same estimate with other parameters."""
        args = self.parameters()
        args.update(kw)
        return ResultRefinement(self.data, **args)

    # ---- plain data
    def to_dict(self):
        d = {"type": NAME}
        d.update(self.parameters())
        data = {k: _encode(self.data[k]) for k in ARRAYS}
        data.update({k: self.data[k] for k in ("energy_sq", "order", "relative", "source")})
        d["data"] = data
        return d

    @classmethod
    def from_dict(cls, d):
        if not isinstance(d, dict) or d.get("type") != NAME or "data" not in d:
            raise InputError("not a %s description: it needs 'type': %r and the estimate's "
                             "'data'" % (NAME, NAME))
        raw = d["data"]
        try:
            data = {k: _decode(raw[k]) for k in ARRAYS}
            data.update({k: raw[k] for k in ("energy_sq", "order")})
        except (KeyError, TypeError, ValueError) as exc:
            raise InputError("%s description: the estimate's data is incomplete or damaged "
                             "(%s)" % (NAME, exc)) from None
        data["relative"] = raw.get("relative")
        data["source"] = raw.get("source", "")
        kw = {p.name: d.get(p.name, p.default) for p in PARAMETERS}
        return cls(data, **kw)

    def summary(self):
        core = self.to_core()
        return ("from %s: target %g %%, spacing %.3g to %.3g mm on %d elements"
                % (self.source or "an estimate", 100 * self.target_error, core.hc, core.ho,
                   len(self.data["tets"])))

    def __repr__(self):
        return "ResultRefinement(%d elements, target_error=%g, max_ratio=%g)" % (
            len(self.data["tets"]), self.target_error, self.max_ratio)


def _data_of_estimate(est):
    """The numbers a pattern keeps of an error estimate with its mesh (``nodes``,
    ``elements``): the corner nodes in use, renumbered, and the tetrahedra."""
    for name in ("nodes", "elements", "indicator", "size", "energy", "order"):
        if not hasattr(est, name):
            raise InputError("a ResultRefinement is made from an error estimate of a solved "
                             "analysis (fm.estimate_error(analysis)) or from the analysis "
                             "itself, not from %s" % type(est).__name__)
    T = np.asarray(est.elements)[:, :4].astype(np.int64)
    used, inv = np.unique(T, return_inverse=True)
    return {"nodes": np.asarray(est.nodes, dtype=np.float64)[used],
            "tets": inv.reshape(-1, 4).astype(np.int32),
            "indicator": np.asarray(est.indicator, dtype=np.float64),
            "size": np.asarray(est.size, dtype=np.float64),
            "energy_sq": float(np.sum(est.energy)), "order": int(est.order),
            "relative": float(getattr(est, "relative", np.nan)),
            "source": str(getattr(est, "source", "") or "")}


def _checked_data(d):
    try:
        out = {"nodes": np.ascontiguousarray(d["nodes"], dtype=np.float64).reshape(-1, 3),
               "tets": np.ascontiguousarray(d["tets"], dtype=np.int32).reshape(-1, 4),
               "indicator": np.ascontiguousarray(d["indicator"], dtype=np.float64).ravel(),
               "size": np.ascontiguousarray(d["size"], dtype=np.float64).ravel(),
               "energy_sq": float(d["energy_sq"]), "order": int(d["order"])}
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError("the estimate's data of a ResultRefinement is incomplete (%s)"
                         % exc) from None
    m = len(out["tets"])
    if m == 0 or len(out["indicator"]) != m or len(out["size"]) != m:
        raise InputError("the estimate's data of a ResultRefinement does not fit together "
                         "(%d elements, %d indicators, %d sizes)"
                         % (m, len(out["indicator"]), len(out["size"])))
    if out["tets"].min() < 0 or out["tets"].max() >= len(out["nodes"]):
        raise InputError("the estimate's elements refer to nodes it does not hold")
    out["relative"] = d.get("relative")
    out["source"] = d.get("source", "") or ""
    return out


def _encode(a):
    a = np.ascontiguousarray(a)
    return {"dtype": a.dtype.str, "shape": list(a.shape),
            "base64": base64.b64encode(a.tobytes()).decode("ascii")}


def _decode(e):
    raw = base64.b64decode(e["base64"].encode("ascii"))
    return np.frombuffer(raw, dtype=np.dtype(e["dtype"])).reshape(e["shape"]).copy()


# --------------------------------------------------------------------- document object
# The NodePattern object (app.patternobject) of PatternType "ResultRefinement" keeps the
# parameters in the properties they declare and the estimate in an included .npz file.

DATA_PROPERTY = "ResultData"
SOURCE_PROPERTY = "ResultSource"


def save_estimate(obj, pattern):
    """Write the estimate of *pattern* into the NodePattern object *obj* (the data file and
    where it comes from); its parameters are in their properties."""
    buf = io.BytesIO()
    d = pattern.data
    np.savez_compressed(buf, **{k: d[k] for k in ARRAYS},
                        meta=np.frombuffer(json.dumps(
                            {"energy_sq": d["energy_sq"], "order": d["order"],
                             "relative": d["relative"], "source": d["source"]}).encode(),
                            dtype=np.uint8))
    folder = tempfile.mkdtemp(prefix="fuzzymesh_result_")
    path = os.path.join(folder, "%s_estimate.npz" % obj.Name)
    with open(path, "wb") as f:
        f.write(buf.getvalue())
    setattr(obj, DATA_PROPERTY, path)
    os.remove(path)
    os.rmdir(folder)
    setattr(obj, SOURCE_PROPERTY, pattern.source)


def load(obj, values):
    """The pattern a NodePattern object of this type describes: the estimate from its data
    file, the parameters *values* read from their properties (0 or none: the default)."""
    path = getattr(obj, DATA_PROPERTY, "")
    if not path or not os.path.exists(path):
        raise InputError("result pattern %s has no estimate: make it again from a solved "
                         "analysis (FuzzyMesh > Adapt, or fm.ResultRefinement(analysis))"
                         % obj.Label)
    try:
        with np.load(path) as z:
            data = {k: z[k] for k in ARRAYS}
            data.update(json.loads(bytes(z["meta"]).decode()))
    except (OSError, ValueError, KeyError) as exc:
        raise InputError("result pattern %s: its estimate file cannot be read (%s): make it "
                         "again from a solved analysis" % (obj.Label, exc)) from None
    kw = {p.name: values.get(p.name) or p.default for p in PARAMETERS}
    return ResultRefinement(data, **kw)


def describe_object(obj):
    """The NodePattern object's line in the mesh panel's pattern list."""
    return "%s  target %g %%, step ratio %g, from %s" % (
        obj.Label, 100 * float(getattr(obj, "TargetError", 0.0)),
        float(getattr(obj, "MaxRatio", 0.0)), getattr(obj, SOURCE_PROPERTY, "") or "an estimate")


def analysis_of_mesh(mesh_obj):
    """The solved analysis a new result pattern of *mesh_obj* is made from: the analysis the
    mesh object is in (None: it is in none)."""
    if mesh_obj is None:
        return None
    from .fem.shellgroups import analysis_of
    return analysis_of(mesh_obj)


TYPE = declare(PatternType(
    NAME, ResultRefinement, ("result",), PARAMETERS,
    pick="nothing: it is made from a solved analysis (FuzzyMesh > Adapt)",
    make=lambda source, values: ResultRefinement(source, **values),
    source="a solved analysis (with a static CalculiX result) or its error estimate",
    default_source=analysis_of_mesh,
    properties=(Property("App::PropertyFileIncluded", DATA_PROPERTY,
                         "Result refinement: the error estimate it was made from (.npz)",
                         None, 2),
                Property("App::PropertyString", SOURCE_PROPERTY,
                         "Result refinement: the result and mesh its estimate comes from", "",
                         1)),
    save=save_estimate, load=load, describe=describe_object, keys=("data",)))
