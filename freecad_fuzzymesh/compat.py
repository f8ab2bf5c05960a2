# SPDX-License-Identifier: LGPL-2.1-or-later
"""What differs between the FreeCAD lines FuzzyMesh supports (0.20 and 1.x), in one place.

Nothing else in FuzzyMesh asks for FreeCAD's version: it calls these names.  Each branch asks
FreeCAD for the feature itself (a factory, a property, a document-object type, a GUI call),
so a line in between (0.21) takes whichever side it has.

=============================  ===============================  ===============================
                               FreeCAD 0.20                     FreeCAD 1.x
=============================  ===============================  ===============================
CalculiX solver factory        makeSolverCalculixCcxTools       makeSolverCalculiXCcxTools
ConstraintForce.Force          float, read in N                 quantity (a float is mN)
ConstraintPressure.Pressure    float, read in MPa               quantity (a float is kPa)
ConstraintDisplacement         xFix / xFree flags               xFree + xDisplacement quantity
shell results                  on the shell's nodes             on expanded 3-D nodes unless
                                                                BeamShellResultOutput3D is off
mesh object type               Fem::FemMeshObjectPython         Fem::FemMeshShapeBaseObjectPython
GUI dock of the task panel     "Combo View"                     "Tasks"
workbench manipulators         none                             Gui.addWorkbenchManipulator
=============================  ===============================  ===============================

Constraint values are always given as quantities with units ("10 kN", "1 MPa", "0 mm"); a bare
number is refused, since it means different units on the two lines and gives a wrong answer,
not an error.  The module imports FreeCAD on first use only (importing the package must not).
"""
from .errors import InputError

#: the property of each quantity-valued constraint value, and its unit on FreeCAD 0.20, where
#: it is a plain float
_FLOAT_UNITS = {"Force": "N", "Pressure": "MPa", "xDisplacement": "mm",
                "yDisplacement": "mm", "zDisplacement": "mm"}
_KINDS = {"1 N": ("a force", "10 kN"), "1 MPa": ("a pressure", "1 MPa"), "1 mm": ("a length", "0 mm")}

LEGACY_MESH_TYPE = "Fem::FemMeshObjectPython"
SHAPE_MESH_TYPE = "Fem::FemMeshShapeBaseObjectPython"
MESH_TYPES = (SHAPE_MESH_TYPE, LEGACY_MESH_TYPE)


def freecad_version():
    """FreeCAD's version as a tuple of ints, (0, 20, 2) or (1, 0, 0): for messages and
    reports only, never for a decision."""
    import FreeCAD
    out = []
    for part in FreeCAD.Version()[:3]:
        digits = "".join(ch for ch in str(part) if ch.isdigit())
        out.append(int(digits) if digits else 0)
    return tuple(out)


# ------------------------------------------------------------------------------- solver
def make_ccx_solver(doc, name="CalculiXccxTools"):
    """The CalculiX (ccxtools) solver object, with the shell results on the shell's own nodes
    (BeamShellResultOutput3D off, as FreeCAD 0.20 writes them)."""
    import ObjectsFem
    factory = (getattr(ObjectsFem, "makeSolverCalculiXCcxTools", None)
               or getattr(ObjectsFem, "makeSolverCalculixCcxTools", None))
    if factory is None:
        raise InputError("this FreeCAD's FEM workbench has no CalculiX ccxtools solver "
                         "(ObjectsFem.makeSolverCalculiXCcxTools): install FreeCAD 0.20 or newer "
                         "with its FEM workbench")
    solver = factory(doc, name)
    if "BeamShellResultOutput3D" in solver.PropertiesList:
        solver.BeamShellResultOutput3D = False
    return solver


# ------------------------------------------------------------------- quantities with units
def quantity(value, like, what):
    """*value* ("10 kN", a FreeCAD Quantity) as a Quantity of the same unit as *like*
    ("1 N"); anything else (a bare number, another unit) raises InputError naming *what*."""
    import FreeCAD
    Q = FreeCAD.Units.Quantity
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        raise InputError("%s: give a quantity with units, e.g. '%s', not the bare number %r (FreeCAD "
                         "0.20 and 1.x read a bare number in different units)"
                         % (what, _example_of(like), value))
    try:
        q = value if isinstance(value, Q) else Q(str(value))
    except Exception as exc:   # FreeCAD raises ValueError or its own parser error
        raise InputError("%s: %r is not a quantity FreeCAD can read (%s); write e.g. '%s'"
                         % (what, value, exc, _example_of(like))) from exc
    if q.Unit != Q(like).Unit:
        raise InputError("%s: %r has the wrong unit, %s is wanted; write e.g. '%s'"
                         % (what, value, _KINDS.get(like, ("a " + like,))[0], _example_of(like)))
    return q


def _example_of(like):
    return _KINDS.get(like, (None, like))[1]


def set_quantity(obj, prop, value):
    """Set a constraint value (Force, Pressure, xDisplacement, ...) from a quantity with units,
    whether the property holds a quantity (1.x) or a float in a fixed unit (0.20)."""
    unit = _FLOAT_UNITS.get(prop)
    if unit is None:
        raise ValueError("set_quantity: no unit known for the property %r" % prop)
    q = quantity(value, "1 " + unit, "%s.%s" % (obj.Label, prop))
    if obj.getTypeIdOfProperty(prop) in ("App::PropertyFloat", "App::PropertyFloatConstraint"):
        setattr(obj, prop, float(q.getValueAs(unit)))
    else:
        setattr(obj, prop, q)
    return q


def get_quantity(obj, prop):
    """A constraint value as a Quantity on both lines (0.20 keeps a float in a fixed unit)."""
    import FreeCAD
    v = getattr(obj, prop)
    if isinstance(v, FreeCAD.Units.Quantity):
        return v
    return FreeCAD.Units.Quantity("%r %s" % (float(v), _FLOAT_UNITS[prop]))


def set_force(constraint, value):
    """ConstraintForce.Force = *value*, a force with units ("10 kN")."""
    return set_quantity(constraint, "Force", value)


def set_pressure(constraint, value):
    """ConstraintPressure.Pressure = *value*, a pressure with units ("1 MPa")."""
    return set_quantity(constraint, "Pressure", value)


def fix_displacement(constraint, dofs):
    """Hold the translations *dofs* (some of "x", "y", "z") of a ConstraintDisplacement at zero
    and leave the others free (0.20: the xFix flags; 1.x: xFree off and xDisplacement 0 mm)."""
    dofs = dofs.lower()
    bad = set(dofs) - set("xyz")
    if bad or not dofs:
        raise InputError("fix_displacement: dofs %r must be letters of 'xyz'" % dofs)
    legacy = "xFix" in constraint.PropertiesList
    for d in "xyz":
        fixed = d in dofs
        setattr(constraint, d + "Free", not fixed)
        if legacy:
            setattr(constraint, d + "Fix", fixed)
        if fixed:
            set_quantity(constraint, d + "Displacement", "0 mm")


def fixed_displacements(constraint):
    """The translations ("xz", ...) a ConstraintDisplacement holds at zero, on both lines."""
    legacy = "xFix" in constraint.PropertiesList
    out = ""
    for d in "xyz":
        if getattr(constraint, d + "Free"):
            continue
        if legacy and not getattr(constraint, d + "Fix"):
            if abs(float(getattr(constraint, d + "Displacement"))) > 0:
                continue
        elif not legacy and abs(get_quantity(constraint, d + "Displacement").Value) > 0:
            continue
        out += d
    return out


# ----------------------------------------------------------------------------- mesh objects
def has_type(name):
    """True when FreeCAD knows the C++ type *name* (modules already imported)."""
    import FreeCAD
    return not FreeCAD.Base.TypeId.fromName(name).isBad()


def mesh_object_type():
    """The document-object type of a new FuzzyMesh mesh: the type FreeCAD's own Gmsh and
    Netgen meshes have (Fem::FemMeshShapeBaseObjectPython, 1.x) where it exists, else
    Fem::FemMeshObjectPython (0.20)."""
    import Fem  # noqa: F401  (registers the Fem types)
    return SHAPE_MESH_TYPE if has_type(SHAPE_MESH_TYPE) else LEGACY_MESH_TYPE


def is_mesh_object(obj):
    """True for a FEM mesh object of either type (what the FEM workbench meshes with)."""
    return obj.isDerivedFrom("Fem::FemMeshObject")


# --------------------------------------------------------------------------------- the GUI
def task_dock(main_window):
    """The dock widget that shows task panels: "Tasks" (1.x), else the "Combo View" (0.20)."""
    from PySide import QtGui
    docks = {d.objectName(): d for d in main_window.findChildren(QtGui.QDockWidget)}
    for name in ("Tasks", "Combo View"):
        if name in docks:
            return docks[name]
    raise LookupError("no task panel dock in this FreeCAD window (docks: %s)"
                      % ", ".join(sorted(docks)))


def add_workbench_manipulator(manipulator):
    """Install a workbench manipulator where FreeCAD has them (1.x); False where it has not."""
    import FreeCADGui
    add = getattr(FreeCADGui, "addWorkbenchManipulator", None)
    if add is None:
        return False
    add(manipulator)
    return True


def remove_workbench_manipulator(manipulator):
    import FreeCADGui
    remove = getattr(FreeCADGui, "removeWorkbenchManipulator", None)
    if remove is not None:
        remove(manipulator)


def user_mod_dir():
    """The Mod folder of the user's FreeCAD (where a workbench is installed by hand)."""
    import os
    import FreeCAD
    return os.path.join(FreeCAD.getUserAppDataDir(), "Mod")
