# SPDX-License-Identifier: LGPL-2.1-or-later
"""Headless batch meshing: ``fuzzymesh mesh part.step --spacing 4 --order 2 -o part.inp``;
headless adaptive meshing: ``fuzzymesh adapt part.FCStd --target-error 0.05``.

Run it with FreeCAD's Python (``python3 -m freecad_fuzzymesh ...`` on Debian's /usr/bin/python3,
or the ``fuzzymesh`` launcher that scripts/setup.sh installs); it finds FreeCAD's libraries
itself (``freecad_env.ensure``).

    input   .step/.stp, .iges/.igs, .brep/.brp, .FCStd (the first visible Part object with a
            solid, or --object NAME)
    output  .inp .unv .vtk .med .z88 through FreeCAD's FEM mesh writers; .FCStd holds the Part
            object and a FuzzyMesh mesh object; .obj .off .stl .ply through OpenMesh (the
            shell elements, or the boundary of a solid mesh)

Progress goes to stderr, one line per stage; nothing but ``info`` (the listing) and ``adapt``
(the history) writes to stdout.  Every
failure is one line on stderr that names the file and the fault, and the exit code says
which kind of failure it was (EXIT_* below).
"""
import argparse
import json
import os
import sys
import time

EXIT_OK = 0
EXIT_INTERNAL = 1
EXIT_USAGE = 2
EXIT_INPUT = 3
EXIT_MESH = 4
EXIT_OUTPUT = 5

INPUTS = {".step": "step", ".stp": "step", ".iges": "iges", ".igs": "iges", ".brep": "brep",
          ".brp": "brep", ".fcstd": "fcstd"}
FEM_OUTPUTS = (".inp", ".unv", ".vtk", ".med", ".z88")
SURFACE_OUTPUTS = (".obj", ".off", ".stl", ".ply")
OUTPUTS = FEM_OUTPUTS + (".fcstd",) + SURFACE_OUTPUTS

EPILOG = """\
exit codes:
  0  the mesh was written
  1  internal error (a bug: please report it with the input file)
  2  usage: a wrong or missing option
  3  input: the input file or the patterns file is missing, unreadable or not understood,
     or it holds no shape of the kind asked for (no solid for --kind solid)
  4  geometry or meshing: the shape cannot be meshed with these settings
  5  output: the output file cannot be written
progress goes to stderr, one line per stage; a failure is the last line, and with -q the
only one.

geometry pattern: unless --no-feature-size, the spacing is bounded by what the shape needs
  (curvature: --per-radian elements per radian; thin walls: --layers layers through them;
  short edges, narrow faces, narrow gaps); a user's finer pattern keeps its spacing.

patterns file (--patterns): a JSON list of pattern dicts, e.g.
  [{"type": "Uniform", "spacing": 4},
   {"type": "Hole", "anchor": "Edge3", "spacing": 0.5, "extent": 15},
   {"type": "Corner", "anchor": [0, 0, 10], "spacing": 0.5, "extent": 5}]
  an anchor is a sub-element name of the input shape ("Edge3", "Face2", "Vertex5"), a point,
  a list of points, or the numeric anchor dict that the scripting API's to_dict() writes.
  Patterns anchored on a sub-element also give mesh groups (Hole1, CrackTip1, ...).
  The types, what they are placed on and their keys:
%(types)s

groups (--group NAME=Face3,Face5, repeatable): node and face groups NAME_Nodes / NAME_Faces
  in the FEM mesh (as FreeCAD's CalculiX writer looks them up); in an .inp file *NSET NAME
  and, for solids, *SURFACE NAME (element faces) or, for shells, *ELSET NAME.
  'fuzzymesh info part.step' lists the faces, edges and vertices with their numbers.
"""


def epilog():
    """EPILOG with the pattern types of the registry (each declared once)."""
    import textwrap
    from . import registry
    rows = []
    for t in registry.types():
        if t.name == "FeatureSize":
            continue                # the geometry pattern has its own options
        keys = ((["anchor"] if t.anchored else []) + list(t.keys)
                + [p.key + ("" if p.default is registry.REQUIRED else "?") for p in t.parameters])
        rows.extend(textwrap.wrap("%s (%s): %s" % (t.name, ", ".join(t.placed_on),
                                                   ", ".join(keys)),
                                  92, initial_indent="    ", subsequent_indent="      "))
    return EPILOG % {"types": "\n".join(rows) + "\n  (?: optional)"}


ADAPT_EPILOG = """\
exit codes: 0 the loop ended (converged, or stopped after --max-steps: the history says
which) and the document was written; 2 usage; 3 the document has no analysis, no FuzzyMesh
mesh, no material, or cannot be read; 4 meshing or CalculiX failed (the last solved mesh is
kept in the document written); 5 the output cannot be written.

example:
  fuzzymesh adapt bracket.FCStd --target-error 0.05 --quantity max_von_mises -o out.FCStd
"""


class CliError(Exception):
    """A failure with its exit code; the message is the one line printed on stderr."""

    def __init__(self, code, message):
        super().__init__(message)
        self.code = code


class _Parser(argparse.ArgumentParser):
    """argparse with one-line usage errors and exit code 2."""

    def error(self, message):
        raise CliError(EXIT_USAGE, "%s: %s (see --help)" % (self.prog, message))


def _positive(cast, what):
    def conv(text):
        try:
            v = cast(text)
        except ValueError:
            raise argparse.ArgumentTypeError("%s must be a number, got %r" % (what, text))
        if v <= 0:
            raise argparse.ArgumentTypeError("%s must be > 0, got %r" % (what, text))
        return v
    return conv


def _non_negative_int(text):
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError("must be a whole number, got %r" % text)
    if v < 0:
        raise argparse.ArgumentTypeError("must be >= 0, got %r" % text)
    return v


def _default_per_radian():
    from .cad import features
    return features.PER_RADIAN


def feature_size_of(args):
    """mesh_shape's ``feature_size`` for the geometry-pattern options."""
    from . import patterns as pat
    if args.no_feature_size:
        if args.layers is not None or args.per_radian is not None:
            raise CliError(EXIT_USAGE, "fuzzymesh: --layers and --per-radian set the geometry "
                           "pattern, which --no-feature-size leaves out: give one or the other")
        return False
    if args.layers is None and args.per_radian is None:
        return True
    return pat.FeatureSize(layers=args.layers, per_radian=args.per_radian)


def build_parser():
    p = _Parser(prog="fuzzymesh", description="FuzzyMesh: finite-element meshes of CAD "
                "shapes by fuzzy node patterns (solid tetrahedra, shell triangles or quads).",
                epilog=epilog(), formatter_class=argparse.RawDescriptionHelpFormatter)
    from . import __version__, registry
    p.add_argument("--version", action="version", version="fuzzymesh %s" % __version__)
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    m = sub.add_parser("mesh", help="mesh a CAD file and write the mesh",
                       description="Mesh a CAD file and write the mesh.", epilog=epilog(),
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    m.add_argument("input", help="CAD file: .step .stp .iges .igs .brep .brp .FCStd")
    m.add_argument("-o", "--output", required=True,
                   help="mesh file: .inp .unv .vtk .med .z88 .FCStd, or for surfaces "
                        ".obj .off .stl .ply")
    m.add_argument("--spacing", type=_positive(float, "--spacing"),
                   help="node spacing of the uniform base pattern, mm (or a Uniform pattern "
                        "in --patterns, or --target-nodes alone)")
    m.add_argument("--order", type=int, choices=(1, 2), default=2,
                   help="element order: 1 linear, 2 quadratic with mid-side nodes on the "
                        "geometry (default 2)")
    m.add_argument("--kind", choices=("solid", "shell"), default="solid",
                   help="solid: tetrahedra; shell: triangles or quads on the faces "
                        "(default solid)")
    m.add_argument("--quads", action="store_true", help="shells: an all-quad mesh")
    m.add_argument("--smoothing", type=_non_negative_int, default=5,
                   help="Laplacian smoothing iterations (default 5)")
    m.add_argument("--target-nodes", type=_positive(int, "--target-nodes"),
                   help="scale the spacing field to reach about this many nodes")
    m.add_argument("--gradation", type=_positive(float, "--gradation"),
                   help="largest spacing ratio between neighbouring elements")
    m.add_argument("--no-feature-size", action="store_true",
                   help="leave out the geometry's pattern (by default the spacing is bounded "
                        "by curvature, short edges, narrow faces, thin walls and gaps)")
    m.add_argument("--layers", type=_positive(int, "--layers"),
                   help="geometry pattern: element layers at least through a thin wall "
                        "(default 2)")
    m.add_argument("--per-radian", type=_positive(float, "--per-radian"),
                   help="geometry pattern: elements at least per radian of arc (default %g)"
                        % _default_per_radian())
    m.add_argument("--patterns", metavar="FILE.json", help="node patterns (see below)")
    m.add_argument("--suggest", action="store_true",
                   help="add the automatic pattern suggestions (holes, re-entrant edges and "
                        "corners, fillets) to the patterns (solids)")
    m.add_argument("--group", action="append", default=[], metavar="NAME=Face3,Face5",
                   help="a node and face group of the named faces (repeatable)")
    m.add_argument("--object", metavar="NAME",
                   help="FCStd input: the document object to mesh (Name or Label)")
    m.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    a = sub.add_parser("adapt", help="adapt the mesh of a FreeCAD analysis to its CalculiX "
                       "result: solve, estimate the error, re-mesh, until it settles",
                       description="Solve the static analysis of a FreeCAD document with "
                       "CalculiX, estimate the error of the result (Zienkiewicz-Zhu, energy "
                       "norm), re-mesh its FuzzyMesh mesh with a result pattern and solve "
                       "again, until the estimated error or a quantity settles.  The history "
                       "goes to stdout, progress to stderr; the adapted document is saved.",
                       epilog=ADAPT_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    a.add_argument("input", help="a FreeCAD document (.FCStd) with a static CalculiX analysis "
                                 "whose mesh is a FuzzyMesh mesh")
    a.add_argument("-o", "--output", help="the adapted document (default: INPUT_adapted.FCStd "
                                          "beside the input; the input is never overwritten "
                                          "unless named here)")
    a.add_argument("--analysis", metavar="NAME", help="the analysis (Name or Label) when the "
                                                      "document has several")
    result = {q.name: q.default for q in registry.get("ResultRefinement").parameters}
    a.add_argument("--target-error", type=_positive(float, "--target-error"),
                   default=result["target_error"],
                   help="relative error in the energy norm to reach (default %g = %g %%%%)"
                        % (result["target_error"], 100 * result["target_error"]))
    a.add_argument("--max-steps", type=_non_negative_int, default=6,
                   help="most re-meshing steps (default 6)")
    a.add_argument("--quantity", metavar="Q",
                   help="a quantity of interest that must settle: max_von_mises, "
                        "max_displacement or displacement:X,Y,Z (mm)")
    a.add_argument("--quantity-tol", type=_positive(float, "--quantity-tol"), default=0.01,
                   help="relative change of the quantity that counts as settled (default 0.01)")
    # the result pattern's parameters, with its defaults (``resultpattern``)
    a.add_argument("--max-ratio", type=_positive(float, "--max-ratio"),
                   default=result["max_ratio"],
                   help="largest change of the local spacing in one step (default %g)"
                        % result["max_ratio"])
    a.add_argument("--gradation", type=_positive(float, "--gradation"),
                   default=result["gradation"],
                   help="largest growth of the spacing from one node to the next (default %g)"
                        % result["gradation"])
    a.add_argument("--min-spacing", type=_positive(float, "--min-spacing"),
                   help="finest spacing the loop may ask for, mm")
    a.add_argument("--max-spacing", type=_positive(float, "--max-spacing"),
                   help="coarsest spacing, mm (default: the mesh's base spacing)")
    a.add_argument("--history", metavar="FILE.json|FILE.csv",
                   help="also write the history to this file")
    a.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    i = sub.add_parser("info", help="list the solids, faces, edges and vertices of a CAD file",
                       description="List the sub-elements of a CAD file (their numbers are "
                                   "the names --group and --patterns use).")
    i.add_argument("input")
    i.add_argument("--object", metavar="NAME")
    return p


# ------------------------------------------------------------------------------ input

def _freecad():
    from . import freecad_env
    from .errors import FuzzyMeshError
    try:
        return freecad_env.ensure()
    except FuzzyMeshError as exc:
        raise CliError(EXIT_INTERNAL, "fuzzymesh: %s" % exc)


def _input_kind(path):
    ext = os.path.splitext(path)[1].lower()
    if ext not in INPUTS:
        raise CliError(EXIT_USAGE, "fuzzymesh: %s: unknown input type %r: give a .step, .iges, "
                       ".brep or .FCStd file" % (path, ext or "(no extension)"))
    return INPUTS[ext]


def _check_readable(path):
    if not os.path.exists(path):
        raise CliError(EXIT_INPUT, "fuzzymesh: %s: no such file" % path)
    if os.path.isdir(path):
        raise CliError(EXIT_INPUT, "fuzzymesh: %s: is a folder, not a CAD file" % path)
    try:
        with open(path, "rb") as f:
            head = f.read(1)
    except OSError as exc:
        raise CliError(EXIT_INPUT, "fuzzymesh: %s: cannot be read (%s)"
                       % (path, exc.strerror or exc))
    if not head:
        raise CliError(EXIT_INPUT, "fuzzymesh: %s: the file is empty" % path)


def _one_line(text):
    return " ".join(str(text).split())


def load_shape(path, object_name=None, kind="solid"):
    """(shape, description, document object or None) of a CAD file; CliError(EXIT_INPUT)
    when the file is missing, unreadable or holds no usable shape."""
    fmt = _input_kind(path)
    _check_readable(path)
    FreeCAD = _freecad()
    import Part
    if fmt == "fcstd":
        return _load_fcstd(FreeCAD, path, object_name, kind)
    if object_name:
        raise CliError(EXIT_USAGE, "fuzzymesh: --object is for .FCStd input only")
    try:
        shape = Part.read(path)
    except Exception as exc:
        raise CliError(EXIT_INPUT, "fuzzymesh: %s: cannot read it as %s (%s)"
                       % (path, fmt.upper(), _one_line(_occ_message(exc))))
    if shape.isNull() or not (shape.Faces or shape.Edges):
        raise CliError(EXIT_INPUT, "fuzzymesh: %s: no geometry in it (not a %s file, or an "
                       "empty one)" % (path, fmt.upper()))
    return shape, os.path.basename(path), None


def _occ_message(exc):
    msg = str(exc)
    for prefix in ("FreeCAD exception thrown (", ):
        if msg.startswith(prefix) and msg.endswith(")"):
            msg = msg[len(prefix):-1]
    return msg or type(exc).__name__


def _load_fcstd(FreeCAD, path, object_name, kind):
    try:
        doc = FreeCAD.openDocument(os.path.abspath(path), True)
    except Exception as exc:
        raise CliError(EXIT_INPUT, "fuzzymesh: %s: cannot open it as a FreeCAD document (%s)"
                       % (path, _one_line(_occ_message(exc))))
    parts = [o for o in doc.Objects if o.isDerivedFrom("Part::Feature")
             and not o.Shape.isNull()]
    if object_name:
        hits = [o for o in doc.Objects if object_name in (o.Name, o.Label)]
        if not hits:
            raise CliError(EXIT_INPUT, "fuzzymesh: %s: no object named %r (Part objects: %s)"
                           % (path, object_name, ", ".join(o.Name for o in parts) or "none"))
        obj = hits[0]
        if not hasattr(obj, "Shape") or obj.Shape.isNull():
            raise CliError(EXIT_INPUT, "fuzzymesh: %s: object %s has no shape"
                           % (path, object_name))
        return obj.Shape.copy(), "%s:%s" % (os.path.basename(path), obj.Name), obj

    def usable(o):
        return bool(o.Shape.Solids) if kind == "solid" else bool(o.Shape.Faces)

    def visible(o):
        return bool(getattr(o, "Visibility", True))
    # the first visible Part object with a solid; else the first one no other object uses
    for cands in ([o for o in parts if usable(o) and visible(o)],
                  [o for o in parts if usable(o) and not o.InList]):
        if cands:
            o = cands[0]
            return o.Shape.copy(), "%s:%s" % (os.path.basename(path), o.Name), o
    what = "a solid" if kind == "solid" else "faces"
    raise CliError(EXIT_INPUT, "fuzzymesh: %s: no Part object with %s in the document "
                   "(objects: %s)" % (path, what, ", ".join(o.Name for o in doc.Objects)
                                      or "none"))


def solid_of(shape, path):
    """The shape to mesh as a solid: its solid(s), or a solid made of its faces when they
    close (IGES files carry faces only); CliError(EXIT_INPUT) when there is none."""
    import Part
    if shape.Solids:
        return shape.Solids[0] if len(shape.Solids) == 1 else shape
    if shape.Faces:
        try:
            sh = Part.Shell(shape.Faces) if len(shape.Faces) > 1 else None
            if sh is None or not sh.isClosed():
                sewn = shape.copy()
                sewn.sewShape()
                shells = sewn.Shells or ([Part.Shell(sewn.Faces)] if sewn.Faces else [])
                sh = shells[0] if len(shells) == 1 else None
            if sh is not None and sh.isClosed():
                solid = Part.Solid(sh)
                if solid.Volume < 0:
                    solid.reverse()
                if solid.isValid() and abs(solid.Volume) > 0:
                    return solid
        except Exception:
            pass
        raise CliError(EXIT_INPUT, "fuzzymesh: %s: the shape has %d face(s) but no solid, and "
                       "they do not sew into a closed shell: mesh it with --kind shell, or "
                       "export the part as STEP, which keeps its solids"
                       % (path, len(shape.Faces)))
    raise CliError(EXIT_INPUT, "fuzzymesh: %s: the shape has no solid and no faces (%d edges): "
                   "a solid mesh needs a solid" % (path, len(shape.Edges)))


# ------------------------------------------------------------------------------ patterns

def load_patterns(path, shape):
    """(patterns, groups) from a JSON patterns file; anchors given as sub-element names are
    resolved against *shape*."""
    if not os.path.exists(path):
        raise CliError(EXIT_INPUT, "fuzzymesh: %s: no such patterns file" % path)
    try:
        with open(path) as f:
            data = json.load(f)
    except OSError as exc:
        raise CliError(EXIT_INPUT, "fuzzymesh: %s: cannot be read (%s)"
                       % (path, exc.strerror or exc))
    except ValueError as exc:
        raise CliError(EXIT_INPUT, "fuzzymesh: %s: not valid JSON (%s)" % (path, exc))
    groups = {}
    if isinstance(data, dict):
        groups = data.get("groups", {}) or {}
        data = data.get("patterns")
    if not isinstance(data, list):
        raise CliError(EXIT_INPUT, "fuzzymesh: %s: expected a JSON list of pattern objects "
                       "(or {\"patterns\": [...]})" % path)
    if not isinstance(groups, dict) or not all(
            isinstance(v, list) and all(isinstance(s, str) for s in v) for v in groups.values()):
        raise CliError(EXIT_INPUT, "fuzzymesh: %s: \"groups\" must map names to lists of "
                       "sub-element names, e.g. {\"Fixed\": [\"Face1\"]}" % path)
    out = []
    for k, d in enumerate(data):
        try:
            out.append(pattern_of(d, shape))
        except CliError:
            raise
        except Exception as exc:
            what = d.get("type", "?") if isinstance(d, dict) else type(d).__name__
            raise CliError(EXIT_INPUT, "fuzzymesh: %s: pattern %d (%s): %s"
                           % (path, k + 1, what, _one_line(exc)))
    return out, groups


def pattern_of(d, shape):
    """A pattern from its dict; an anchor that is a sub-element name ("Edge3") is taken from
    *shape* (a selection anchor, so the pattern remembers the name)."""
    from . import patterns as pat, registry
    from .errors import InputError
    if not isinstance(d, dict):
        raise InputError("expected an object like {\"type\": \"Hole\", ...}")
    anchor = d.get("anchor")
    if isinstance(anchor, list) and any(isinstance(a, str) for a in anchor):
        raise InputError("give one sub-element as the anchor (\"Edge3\"), not a list")
    if d.get("type") == "Uniform" or not isinstance(anchor, (str, list)):
        return pat.pattern_from_dict(d)      # numeric anchor dicts, as to_dict() writes them
    t = d.get("type")
    decl = registry.get(t) if isinstance(t, str) else None
    if decl is None:
        raise InputError("unknown pattern type %r; one of %s"
                         % (t, ", ".join(registry.names())))
    cls = decl.cls
    kw = {k: v for k, v in d.items() if k not in ("type", "anchor", "ref", "ref_object")}
    if isinstance(anchor, str):
        if not hasattr(shape, "getElement"):
            raise InputError("anchor %r needs a shape" % anchor)
        try:
            shape.getElement(anchor)
        except Exception:
            raise InputError("the shape has no %s (it has %d faces, %d edges, %d vertices)"
                             % (anchor, len(shape.Faces), len(shape.Edges),
                                len(shape.Vertexes))) from None
        a = (shape, anchor)
    else:
        a = anchor
    for q in decl.parameters:                # JSON keys that are not the keyword
        if q.key != q.name and q.key in kw:
            kw[q.name] = kw.pop(q.key)
    try:
        p = cls(a, **kw)
    except TypeError as exc:
        import inspect
        params = list(inspect.signature(cls.__init__).parameters.values())[2:]
        known = [q.name for q in params]
        unknown = sorted(set(kw) - set(known))
        if not unknown:
            lacking = [q.name for q in params if q.default is q.empty and q.name not in kw]
            if lacking:
                raise InputError("lacks %s" % ", ".join(lacking)) from None
            raise InputError(_one_line(exc)) from None
        raise InputError("unknown key%s %s; a %s takes %s" % (
            "s" if len(unknown) > 1 else "", ", ".join(unknown), t,
            ", ".join(k for k in known if k != "ref"))) from None
    if isinstance(anchor, str):
        p.ref = anchor
    return p


# ------------------------------------------------------------------------------ output

def _check_output(path):
    ext = os.path.splitext(path)[1].lower()
    if ext not in OUTPUTS:
        raise CliError(EXIT_USAGE, "fuzzymesh: %s: unknown output type %r: give one of %s"
                       % (path, ext or "(no extension)", " ".join(OUTPUTS)))
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise CliError(EXIT_OUTPUT, "fuzzymesh: %s: the folder %s does not exist"
                       % (path, folder))
    if not os.access(folder, os.W_OK) or (os.path.exists(path) and not os.access(path, os.W_OK)):
        raise CliError(EXIT_OUTPUT, "fuzzymesh: %s: not writable" % path)
    return ext


def write_mesh(mesh, path, shape, groups, patterns, settings, source):
    """Write *mesh* to *path* by its extension; CliError(EXIT_OUTPUT) when that fails."""
    from .fem import groups as fg
    ext = os.path.splitext(path)[1].lower()
    try:
        if ext in FEM_OUTPUTS:
            femmesh = fg.add_to_femmesh(mesh.to_femmesh(), groups)
            femmesh.write(path)
            if not os.path.exists(path) or os.path.getsize(path) == 0:
                raise CliError(EXIT_OUTPUT, "fuzzymesh: %s: FreeCAD's writer wrote nothing"
                               % path)
            if ext == ".inp" and groups:
                with open(path, "a") as f:
                    f.write(fg.inp_text(mesh, groups, path))
        elif ext in SURFACE_OUTPUTS:
            from .core.surface import SurfaceMesh
            SurfaceMesh.from_mesh(mesh).write(path)
        else:
            _write_fcstd(mesh, path, shape, groups, patterns, settings, source)
    except CliError:
        raise
    except Exception as exc:
        raise CliError(EXIT_OUTPUT, "fuzzymesh: %s: cannot write the mesh (%s)"
                       % (path, _one_line(exc)))


def _write_fcstd(mesh, path, shape, groups, patterns, settings, source):
    import FreeCAD
    import Part  # noqa: F401
    from . import make_mesh
    from .app import meshobject
    from .fem import groups as fg
    name = os.path.splitext(os.path.basename(path))[0] or "mesh"
    doc = FreeCAD.newDocument("fuzzymesh_out")
    try:
        part = doc.addObject("Part::Feature", "Part")
        part.Label = os.path.splitext(source)[0].replace(":", "_") or "Part"
        part.Shape = shape
        obj = make_mesh(doc, part, patterns, name="FuzzyMesh", **settings)
        meshobject.apply_mesh(obj, mesh)
        obj.FemMesh = fg.add_to_femmesh(obj.FemMesh.copy(), groups)
        doc.Label = name
        doc.saveAs(os.path.abspath(path))
    finally:
        FreeCAD.closeDocument(doc.Name)


# ------------------------------------------------------------------------------ commands

class _Progress:
    """One stderr line per stage: fraction, stage and the elapsed time."""

    def __init__(self, quiet):
        self.quiet = quiet
        self.t0 = time.perf_counter()

    def __call__(self, fraction, text):
        self.say("%3d%% %s" % (round(100 * fraction), text))
        return True

    def say(self, text):
        if not self.quiet:
            sys.stderr.write("fuzzymesh: [%6.1f s] %s\n" % (time.perf_counter() - self.t0, text))
            sys.stderr.flush()


def cmd_mesh(args):
    from .errors import FuzzyMeshError, InputError, CancelledError
    from .fem import groups as fg
    ext_out = _check_output(args.output)
    if ext_out in SURFACE_OUTPUTS and args.order == 2:
        args.order = 1          # OBJ/OFF/STL/PLY hold straight-sided faces
    named = {}
    for spec in args.group:
        try:
            name, subs = fg.parse_group_spec(spec)
        except InputError as exc:
            raise CliError(EXIT_USAGE, "fuzzymesh: --group: %s" % exc)
        named[name] = named.get(name, []) + subs
    shape, source, _ = load_shape(args.input, args.object, args.kind)
    if args.kind == "solid":
        shape = solid_of(shape, args.input)
    elif not shape.Faces:
        raise CliError(EXIT_INPUT, "fuzzymesh: %s: the shape has no faces to mesh as a shell"
                       % args.input)
    patterns, file_groups = ([], {})
    if args.patterns:
        patterns, file_groups = load_patterns(args.patterns, shape)
    from . import patterns as pat
    has_base = any(isinstance(p, pat.Uniform) for p in patterns)
    if args.spacing is not None:
        patterns = [pat.Uniform(args.spacing)] + [p for p in patterns
                                                  if not isinstance(p, pat.Uniform)]
    elif not has_base:
        if args.target_nodes is None:
            raise CliError(EXIT_USAGE, "fuzzymesh: give --spacing (mm), a Uniform pattern in "
                           "--patterns, or --target-nodes")
        patterns = [pat.Uniform(_spacing_for(shape, args.target_nodes, args.kind))] + patterns
    prog = _Progress(args.quiet)
    if args.suggest:
        patterns += suggested_patterns(shape, patterns, args, prog)
    for name, subs in file_groups.items():
        named[name] = named.get(name, []) + subs
    for name, subs in fg.pattern_groups(patterns, shape).items():
        named.setdefault(name, subs)
    settings = dict(kind=args.kind, order=args.order, smoothing=args.smoothing,
                    target_nodes=args.target_nodes, quads=args.quads,
                    gradation=args.gradation, feature_size=feature_size_of(args))
    prog.say("%s: %d solid(s), %d faces, %d edges; %s" % (
        source, len(shape.Solids), len(shape.Faces), len(shape.Edges),
        ", ".join(repr(p) for p in patterns)))
    import freecad_fuzzymesh as fm
    try:
        mesh = fm.mesh_shape(shape, patterns, progress=prog, **settings)
    except CancelledError as exc:
        raise CliError(EXIT_MESH, "fuzzymesh: %s: %s" % (args.input, exc))
    except FuzzyMeshError as exc:
        msg = _one_line(exc).replace("target_nodes", "--target-nodes")
        raise CliError(EXIT_MESH, "fuzzymesh: %s: cannot mesh it: %s" % (args.input, msg))
    try:
        groups = fg.mesh_groups(mesh, shape, named)
    except InputError as exc:
        raise CliError(EXIT_INPUT, "fuzzymesh: %s: %s" % (args.input, _one_line(exc)))
    t = time.perf_counter()
    write_mesh(mesh, args.output, shape, groups, patterns, settings, source)
    q = mesh.quality()
    figures = ", ".join("%s %.3g" % (k, q[k]) for k in
                        ("min_dihedral_deg", "min_sicn", "min_angle_deg", "inverted",
                         "straightened_midnodes") if k in q)
    prog.say("wrote %s: %d nodes, %s%s; %s (write %.1f s)" % (
        args.output, len(mesh.nodes), mesh.describe_elements(),
        (", groups " + " ".join(sorted(groups))) if groups else "", figures,
        time.perf_counter() - t))
    return EXIT_OK


def suggested_patterns(shape, patterns, args, prog):
    """Patterns from ``cad.suggest`` at the base spacing, except on sub-elements that a given
    pattern already references."""
    from . import patterns as pat, registry
    from .errors import FuzzyMeshError
    if args.kind != "solid":
        raise CliError(EXIT_USAGE, "fuzzymesh: --suggest works on solids (it tells re-entrant "
                       "edges by what is inside): use it with --kind solid")
    from .cad import suggest
    base = min(p.spacing for p in patterns if isinstance(p, pat.Uniform))
    taken = {getattr(p, "ref", None) for p in patterns}
    try:
        found = suggest.suggest(shape, base)
    except FuzzyMeshError as exc:
        raise CliError(EXIT_MESH, "fuzzymesh: %s: --suggest: %s" % (args.input, _one_line(exc)))
    out = []
    for sug in found:
        if sug.ref in taken:
            continue
        kw = dict(spacing=sug.spacing, extent=sug.extent)
        if sug.type == "Hole" and sug.depth > 0:
            kw["depth"] = sug.depth
        try:
            p = registry.get(sug.type).cls((shape, sug.ref), **kw)
        except FuzzyMeshError as exc:
            prog.say("suggestion %s on %s left out: %s" % (sug.type, sug.ref, _one_line(exc)))
            continue
        p.ref = sug.ref
        out.append(p)
        prog.say("suggested %s on %s: spacing %g, extent %g (%s)"
                 % (sug.type, sug.ref, sug.spacing, sug.extent, sug.reason))
    if not found:
        prog.say("no suggestions for this shape")
    return out


def _spacing_for(shape, n, kind):
    """A base spacing that gives about *n* nodes (the mesher then scales it to the target)."""
    if kind == "solid" and shape.Volume > 0:
        return max((1.2 * shape.Volume / n) ** (1.0 / 3.0), 1e-6)
    return max((1.15 * shape.Area / n) ** 0.5, 1e-6)


def cmd_info(args):
    shape, source, _ = load_shape(args.input, args.object, kind="shell")
    note = ""
    if not shape.Solids and shape.Faces:
        # number the sub-elements as 'mesh --kind solid' will see them (IGES faces sewn)
        try:
            shape = solid_of(shape, args.input)
            note = " (faces sewn into a solid, as 'mesh --kind solid' numbers them)"
        except CliError:
            pass
    out = sys.stdout
    out.write("%s: %s, %d solid(s), %d faces, %d edges, %d vertices, volume %.6g, area %.6g%s\n"
              % (source, shape.ShapeType, len(shape.Solids), len(shape.Faces),
                 len(shape.Edges), len(shape.Vertexes), shape.Volume, shape.Area, note))
    for i, f in enumerate(shape.Faces):
        c = f.CenterOfMass
        out.write("Face%d  %s  area %.6g  centre (%.4g, %.4g, %.4g)\n"
                  % (i + 1, type(f.Surface).__name__, f.Area, c.x, c.y, c.z))
    for i, e in enumerate(shape.Edges):
        extra = ""
        if hasattr(e.Curve, "Radius"):
            extra = "  radius %.6g" % e.Curve.Radius
        out.write("Edge%d  %s  length %.6g%s\n" % (i + 1, type(e.Curve).__name__, e.Length,
                                                  extra))
    for i, v in enumerate(shape.Vertexes):
        out.write("Vertex%d  (%.6g, %.6g, %.6g)\n" % (i + 1, v.X, v.Y, v.Z))
    return EXIT_OK


def _quantity_arg(text):
    if text is None:
        return None
    if text in ("max_von_mises", "max_displacement"):
        return text
    if text.startswith("displacement:"):
        try:
            xyz = tuple(float(v) for v in text.split(":", 1)[1].split(","))
        except ValueError:
            xyz = ()
        if len(xyz) == 3:
            return ("displacement", xyz)
    raise CliError(EXIT_USAGE, "fuzzymesh adapt: --quantity %r: give max_von_mises, "
                   "max_displacement or displacement:X,Y,Z" % text)


def _analysis_of(doc, path, name):
    from .fem.estimate import fuzzymesh_meshes
    found = [o for o in doc.Objects if o.isDerivedFrom("Fem::FemAnalysis")]
    if name:
        found = [o for o in found if name in (o.Name, o.Label)]
        if not found:
            raise CliError(EXIT_INPUT, "fuzzymesh: %s: no analysis named %r" % (path, name))
    with_mesh = [o for o in found if fuzzymesh_meshes(o)]
    if not with_mesh:
        raise CliError(EXIT_INPUT, "fuzzymesh: %s: no FEM analysis with a FuzzyMesh mesh (%s): "
                       "mesh the part with FuzzyMesh and put the mesh in the analysis"
                       % (path, "analyses: " + ", ".join(o.Label for o in found) if found
                          else "no analysis at all"))
    if len(with_mesh) > 1:
        raise CliError(EXIT_USAGE, "fuzzymesh: %s: %d analyses have a FuzzyMesh mesh (%s): "
                       "choose one with --analysis" % (path, len(with_mesh),
                                                      ", ".join(o.Label for o in with_mesh)))
    return with_mesh[0]


def write_history(history, path):
    import csv
    keys = ["step", "nodes", "dofs", "elements", "error", "quantity", "t_mesh", "t_solve",
            "t_estimate", "t_field", "t_field_eval"]
    if path.lower().endswith(".csv"):
        with open(path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(keys)
            for r in history:
                w.writerow([r[k] for k in keys])
    else:
        with open(path, "w") as f:
            json.dump({"reason": history.reason, "converged": history.converged,
                       "cancelled": history.cancelled,
                       "history": [{k: r[k] for k in keys} for r in history]}, f, indent=1)


def cmd_adapt(args):
    import contextlib
    from .errors import FuzzyMeshError, InputError
    if os.path.splitext(args.input)[1].lower() != ".fcstd":
        raise CliError(EXIT_USAGE, "fuzzymesh adapt: %s: give a FreeCAD document (.FCStd) with "
                       "a static analysis" % args.input)
    _check_readable(args.input)
    out = args.output or os.path.splitext(args.input)[0] + "_adapted.FCStd"
    if os.path.splitext(out)[1].lower() != ".fcstd":
        raise CliError(EXIT_USAGE, "fuzzymesh adapt: -o %s: the output is a .FCStd document"
                       % out)
    _check_output(out)
    quantity = _quantity_arg(args.quantity)
    FreeCAD = _freecad()
    import Fem  # noqa: F401  (registers the FEM types before the document is read)
    import ObjectsFem  # noqa: F401
    try:
        doc = FreeCAD.openDocument(os.path.abspath(args.input))
    except Exception as exc:
        raise CliError(EXIT_INPUT, "fuzzymesh: %s: cannot open it as a FreeCAD document (%s)"
                       % (args.input, _one_line(_occ_message(exc))))
    prog = _Progress(args.quiet)
    history = None
    try:
        analysis = _analysis_of(doc, args.input, args.analysis)
        import freecad_fuzzymesh as fm
        last = [None]

        def progress(fraction, text):
            if text != last[0]:
                prog(fraction, text)
                last[0] = text
            return True
        try:
            with contextlib.redirect_stdout(sys.stderr):    # FreeCAD's writer prints
                history = fm.adapt(analysis, target_error=args.target_error,
                                   max_steps=args.max_steps, quantity=quantity,
                                   quantity_tol=args.quantity_tol, progress=progress,
                                   max_ratio=args.max_ratio, gradation=args.gradation,
                                   min_spacing=args.min_spacing, max_spacing=args.max_spacing)
        except InputError as exc:
            raise CliError(EXIT_INPUT, "fuzzymesh: %s: %s" % (args.input, _one_line(exc)))
        except FuzzyMeshError as exc:
            _save(doc, out)
            raise CliError(EXIT_MESH, "fuzzymesh: %s: %s (the last solved mesh is kept in %s)"
                           % (args.input, _one_line(exc), out))
        _save(doc, out)
    finally:
        FreeCAD.closeDocument(doc.Name)
    sys.stdout.write(history.table() + "\n")
    if args.history:
        try:
            write_history(history, args.history)
        except OSError as exc:
            raise CliError(EXIT_OUTPUT, "fuzzymesh: %s: cannot write the history (%s)"
                           % (args.history, exc.strerror or exc))
    prog.say("wrote %s: %s" % (out, history.reason))
    return EXIT_OK


def _save(doc, path):
    try:
        doc.saveAs(os.path.abspath(path))
    except Exception as exc:
        raise CliError(EXIT_OUTPUT, "fuzzymesh: %s: cannot write the document (%s)"
                       % (path, _one_line(exc)))


def main(argv=None):
    """Run the CLI with *argv* (default sys.argv[1:]); return the exit code."""
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        args = build_parser().parse_args(argv)
        return {"mesh": cmd_mesh, "info": cmd_info, "adapt": cmd_adapt}[args.command](args)
    except CliError as exc:
        sys.stderr.write(_one_line(exc) + "\n")
        return exc.code
    except BrokenPipeError:             # e.g. 'fuzzymesh info x.step | head'
        try:
            sys.stdout = open(os.devnull, "w")
        except OSError:
            pass
        return EXIT_OUTPUT
    except KeyboardInterrupt:
        sys.stderr.write("fuzzymesh: interrupted\n")
        return 130
    except MemoryError:
        sys.stderr.write("fuzzymesh: out of memory: use a larger --spacing or --target-nodes\n")
        return EXIT_MESH
    except Exception as exc:  # a bug: still one line, and a code scripts can tell apart
        where = ""
        tb = exc.__traceback__
        while tb is not None and tb.tb_next is not None:
            tb = tb.tb_next
        if tb is not None:
            where = " at %s:%d" % (os.path.basename(tb.tb_frame.f_code.co_filename),
                                   tb.tb_lineno)
        sys.stderr.write("fuzzymesh: internal error%s: %s: %s (please report it)\n"
                         % (where, type(exc).__name__, _one_line(exc)))
        return EXIT_INTERNAL
