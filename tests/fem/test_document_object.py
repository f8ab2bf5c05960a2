# SPDX-License-Identifier: LGPL-2.1-or-later
"""The FuzzyMesh document object: recompute meshes, save/close/reopen keeps the mesh."""
import os

import FreeCAD
import Part

import freecad_fuzzymesh as fm
from freecad_fuzzymesh.app.meshobject import is_fuzzymesh


def test_save_close_reopen(tmp_path):
    doc = FreeCAD.newDocument("fmdoc")
    box = doc.addObject("Part::Box", "Box")
    box.Length, box.Width, box.Height = 30, 20, 10
    doc.recompute()
    obj = fm.make_mesh(doc, box, [fm.Uniform(spacing=3.0)], order=1)
    doc.recompute()
    # the type of FreeCAD's own Gmsh and Netgen meshes where FreeCAD has it (1.x), else 0.20's
    import Fem  # noqa: F401
    shape_base = not FreeCAD.Base.TypeId.fromName("Fem::FemMeshShapeBaseObjectPython").isBad()
    assert obj.TypeId == ("Fem::FemMeshShapeBaseObjectPython" if shape_base
                          else "Fem::FemMeshObjectPython")
    assert obj.isDerivedFrom("Fem::FemMeshObject")
    assert obj.Shape == box
    n_nodes, n_vols = obj.FemMesh.NodeCount, obj.FemMesh.VolumeCount
    assert n_nodes > 0 and n_vols > 0
    path = str(tmp_path / "fm.FCStd")
    doc.saveAs(path)
    FreeCAD.closeDocument(doc.Name)
    doc = FreeCAD.openDocument(path)
    try:
        obj = doc.getObject("FuzzyMesh")
        assert is_fuzzymesh(obj)
        assert obj.FemMesh.NodeCount == n_nodes
        assert obj.FemMesh.VolumeCount == n_vols
        assert obj.Shape.Name == "Box"
        assert float(obj.BaseSpacing) == 3.0
        # still meshes after restoring: change the spacing and recompute
        obj.BaseSpacing = 5.0
        doc.recompute()
        assert 0 < obj.FemMesh.NodeCount < n_nodes
    finally:
        FreeCAD.closeDocument(doc.Name)


def test_failed_run_keeps_last_good_mesh():
    doc = FreeCAD.newDocument("fmfail")
    try:
        part = doc.addObject("Part::Feature", "Part")
        part.Shape = Part.makeBox(20, 20, 20)
        doc.recompute()
        obj = fm.make_mesh(doc, part, [fm.Uniform(spacing=4.0)], order=1)
        doc.recompute()
        good = obj.FemMesh.NodeCount
        assert good > 0
        part.Shape = Part.Shell(Part.makeBox(20, 20, 20).Faces[:5])   # now an open shell
        doc.recompute()
        assert "open shell" in obj.Status and "last good mesh kept" in obj.Status
        assert obj.FemMesh.NodeCount == good
    finally:
        FreeCAD.closeDocument(doc.Name)


def test_shell_mesh_object_in_an_analysis_gets_constraint_groups():
    import ObjectsFem
    doc = FreeCAD.newDocument("fmshell")
    try:
        part = doc.addObject("Part::Feature", "Plate")
        part.Shape = Part.makePlane(100, 50)
        doc.recompute()
        analysis = ObjectsFem.makeAnalysis(doc, "Analysis")
        pressure = ObjectsFem.makeConstraintPressure(doc, "ConstraintPressure")
        pressure.References = [(part, "Face1")]
        analysis.addObject(pressure)
        obj = fm.make_mesh(doc, part, [fm.Uniform(spacing=10.0)], kind="shell", order=2, quads=True)
        analysis.addObject(obj)
        doc.recompute()
        assert obj.Status.startswith("ok"), obj.Status
        fem = obj.FemMesh
        names = {fem.getGroupName(g): fem.getGroupElementType(g) for g in fem.Groups}
        assert names.get("ConstraintPressure_Faces") == "Face"
        faces = [g for g in fem.Groups if fem.getGroupName(g) == "ConstraintPressure_Faces"][0]
        assert len(fem.getGroupElements(faces)) == fem.FaceCount > 0
        assert obj.Proxy.mesh.element_type == "quad8"
    finally:
        FreeCAD.closeDocument(doc.Name)


def test_shell_mesh_object_reaches_its_target_nodes():
    """The TargetNodes property acts on shell meshes too (within 5 %), and a mixed
    quad-dominant mesh counts its triangles in ElementCount."""
    doc = FreeCAD.newDocument("fmshelltarget")
    try:
        part = doc.addObject("Part::Feature", "Plate")
        part.Shape = Part.makePlane(100, 50)
        doc.recompute()
        obj = fm.make_mesh(doc, part, [fm.Uniform(spacing=10.0)], kind="shell", order=2,
                           target_nodes=1200)
        doc.recompute()
        assert obj.Status.startswith("ok"), obj.Status
        assert abs(obj.FemMesh.NodeCount / 1200.0 - 1) <= 0.05, obj.FemMesh.NodeCount
        assert obj.ElementCount == obj.FemMesh.FaceCount
    finally:
        FreeCAD.closeDocument(doc.Name)


def test_geometry_properties_save_restore_and_migrate(tmp_path):
    """The FeatureSize properties (group Geometry) are saved with the document, switch the
    geometry's pattern, and a document saved without them gets the defaults on opening."""
    from freecad_fuzzymesh.app.meshobject import feature_size_of
    from freecad_fuzzymesh.cad import features
    doc = FreeCAD.newDocument("fmgeo")
    part = doc.addObject("Part::Feature", "Plate")
    part.Shape = Part.makeBox(40, 30, 1.0)
    doc.recompute()
    obj = fm.make_mesh(doc, part, [fm.Uniform(spacing=5.0), fm.FeatureSize(layers=3,
                                                                            per_radian=1.5,
                                                                            gaps=False)],
                       order=1)
    assert obj.getGroupOfProperty("FeatureSize") == "Geometry"
    assert obj.FeatureSize is True and obj.FeatureLayers == 3 and obj.FeaturePerRadian == 1.5
    assert feature_size_of(obj).gaps is False
    assert obj.PatternsData == "[]"             # not a local pattern: the properties hold it
    doc.recompute()
    n_on = obj.FemMesh.NodeCount
    path = str(tmp_path / "geo.FCStd")
    doc.saveAs(path)
    FreeCAD.closeDocument(doc.Name)
    doc = FreeCAD.openDocument(path)
    try:
        obj = doc.getObject("FuzzyMesh")
        assert (obj.FeatureSize, obj.FeatureLayers, obj.FeaturePerRadian) == (True, 3, 1.5)
        assert feature_size_of(obj).gaps is False
        obj.FeatureSize = False
        doc.recompute()
        assert obj.Status.startswith("ok")
        assert obj.FemMesh.NodeCount < n_on / 5    # one layer of slivers without it
        # a document of an older version: no Geometry properties at all
        for name in ("FeatureSize", "FeatureLayers", "FeaturePerRadian", "FeatureOptions"):
            obj.removeProperty(name)
        assert "FeatureSize" not in obj.PropertiesList
        old = str(tmp_path / "old.FCStd")
        doc.saveAs(old)
    finally:
        FreeCAD.closeDocument(doc.Name)
    doc = FreeCAD.openDocument(old)
    try:
        obj = doc.getObject("FuzzyMesh")
        assert obj.FeatureSize is True
        assert obj.FeatureLayers == features.LAYERS
        assert obj.FeaturePerRadian == features.PER_RADIAN
        obj.BaseSpacing = 5.0
        doc.recompute()
        assert obj.Status.startswith("ok"), obj.Status
        assert obj.FemMesh.NodeCount > 5 * 124
    finally:
        FreeCAD.closeDocument(doc.Name)
