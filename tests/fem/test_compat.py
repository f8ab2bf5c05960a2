# SPDX-License-Identifier: LGPL-2.1-or-later
"""freecad_fuzzymesh.compat on the FreeCAD that runs the suite (0.20 or 1.x): each name does
what it says on this line, and the branch it takes is the one this FreeCAD has.  `make test`
runs the 0.20 side, `make test-freecad1` the 1.x side."""
import FreeCAD
import pytest

from freecad_fuzzymesh import compat
from freecad_fuzzymesh.errors import InputError


@pytest.fixture
def doc():
    d = FreeCAD.newDocument("compat")
    yield d
    FreeCAD.closeDocument(d.Name)


def test_version_is_a_tuple_of_ints():
    v = compat.freecad_version()
    assert len(v) == 3 and all(isinstance(x, int) for x in v)
    assert v >= (0, 20, 0)


def test_ccx_solver_with_shell_results_on_shell_nodes(doc):
    import ObjectsFem
    solver = compat.make_ccx_solver(doc, "Solver")
    assert solver.isDerivedFrom("Fem::FemSolverObjectPython")
    assert solver.Proxy.Type == "Fem::SolverCcxTools"
    renamed = hasattr(ObjectsFem, "makeSolverCalculiXCcxTools")
    assert renamed or hasattr(ObjectsFem, "makeSolverCalculixCcxTools")
    if "BeamShellResultOutput3D" in solver.PropertiesList:
        assert solver.BeamShellResultOutput3D is False


def test_force_is_set_from_a_quantity(doc):
    import ObjectsFem
    con = ObjectsFem.makeConstraintForce(doc, "Force")
    compat.set_force(con, "10 kN")
    assert compat.get_quantity(con, "Force").getValueAs("N") == pytest.approx(10000.0)
    if con.getTypeIdOfProperty("Force") == "App::PropertyFloat":     # 0.20: a float in N
        assert con.Force == pytest.approx(10000.0)
    else:                                                           # 1.x: a quantity
        assert con.Force.getValueAs("N") == pytest.approx(10000.0)
    compat.set_force(con, FreeCAD.Units.Quantity("2.5 MN"))
    assert compat.get_quantity(con, "Force").getValueAs("kN") == pytest.approx(2500.0)


def test_pressure_is_set_from_a_quantity(doc):
    import ObjectsFem
    con = ObjectsFem.makeConstraintPressure(doc, "Pressure")
    compat.set_pressure(con, "0.01 MPa")
    assert compat.get_quantity(con, "Pressure").getValueAs("MPa") == pytest.approx(0.01)
    if con.getTypeIdOfProperty("Pressure") == "App::PropertyFloat":  # 0.20: a float in MPa
        assert con.Pressure == pytest.approx(0.01)
    else:
        assert con.Pressure.getValueAs("kPa") == pytest.approx(10.0)


@pytest.mark.parametrize("value, words", [(10000.0, ["bare number", "10 kN"]),
                                          (5, ["bare number"]),
                                          ("10 MPa", ["wrong unit", "10 kN"]),
                                          ("ten newtons", ["not a quantity", "10 kN"])])
def test_bad_force_values_are_refused_with_the_fix(doc, value, words):
    import ObjectsFem
    con = ObjectsFem.makeConstraintForce(doc, "Force")
    with pytest.raises(InputError) as info:
        compat.set_force(con, value)
    for w in words:
        assert w in str(info.value)


def test_fix_displacement_holds_the_named_translations(doc):
    con = doc.addObject("Fem::ConstraintDisplacement", "Support")
    compat.fix_displacement(con, "xz")
    assert compat.fixed_displacements(con) == "xz"
    assert (con.xFree, con.yFree, con.zFree) == (False, True, False)
    if "xFix" in con.PropertiesList:                                # 0.20's flags
        assert (con.xFix, con.yFix, con.zFix) == (True, False, True)
    else:                                                           # 1.x: zero displacement
        assert con.xDisplacement.getValueAs("mm") == 0
    compat.fix_displacement(con, "y")
    assert compat.fixed_displacements(con) == "y"
    with pytest.raises(InputError):
        compat.fix_displacement(con, "xw")


def test_mesh_object_type_is_the_shape_based_one_where_it_exists(doc):
    t = compat.mesh_object_type()
    assert t in compat.MESH_TYPES
    assert (t == compat.SHAPE_MESH_TYPE) == compat.has_type(compat.SHAPE_MESH_TYPE)
    obj = doc.addObject(t, "Mesh")
    assert compat.is_mesh_object(obj)
    assert "Shape" in obj.PropertiesList or t == compat.LEGACY_MESH_TYPE
    assert not compat.has_type("Fem::NoSuchType")


def test_user_mod_dir_is_under_freecads_user_data():
    assert compat.user_mod_dir().startswith(FreeCAD.getUserAppDataDir())
    assert compat.user_mod_dir().rstrip("/").endswith("Mod")
