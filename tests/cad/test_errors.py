# SPDX-License-Identifier: LGPL-2.1-or-later
"""Bad input gets a FuzzyMeshError that says what is wrong and what to do."""
import pytest

import FreeCAD
import Part

import freecad_fuzzymesh as fm

V = FreeCAD.Vector


def open_shell():
    box = Part.makeBox(10, 10, 10)
    return Part.Shell(box.Faces[:5])


CASES = {
    "open shell": (open_shell, "open shell", "kind='shell'"),
    "closed shell": (lambda: Part.makeBox(10, 10, 10).Shells[0], "not a solid", "Part.Solid"),
    "compound of faces": (lambda: Part.Compound(Part.makeBox(5, 5, 5).Faces[:2]), "no solid",
                          "kind='shell'"),
    "wire": (lambda: Part.makePolygon([V(0, 0, 0), V(10, 0, 0), V(10, 10, 0)]), "no faces",
             "extrude"),
    "null shape": (lambda: Part.Shape(), "empty", "recompute"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_shape_for_solid(case):
    make, what, todo = CASES[case]
    with pytest.raises(fm.FuzzyMeshError) as err:
        fm.mesh_shape(make(), [fm.Uniform(spacing=2.0)], kind="solid")
    assert what in str(err.value) and todo in str(err.value)


@pytest.mark.parametrize("h", [0.0, -1.0, float("nan"), "abc"])
def test_bad_spacing(h):
    with pytest.raises(fm.FuzzyMeshError) as err:
        fm.mesh_shape(Part.makeBox(10, 10, 10), [fm.Uniform(spacing=h)])
    assert "spacing" in str(err.value)


def test_spacing_that_would_exhaust_memory():
    with pytest.raises(fm.MemoryLimitError) as err:
        fm.mesh_shape(Part.makeBox(1000, 1000, 1000), [fm.Uniform(spacing=0.01)])
    assert "larger spacing" in str(err.value)


def test_no_patterns_and_bad_settings():
    box = Part.makeBox(10, 10, 10)
    with pytest.raises(fm.FuzzyMeshError, match="pattern"):
        fm.mesh_shape(box, [])
    with pytest.raises(fm.FuzzyMeshError, match="order"):
        fm.mesh_shape(box, [fm.Uniform(spacing=2)], order=3)
    with pytest.raises(fm.FuzzyMeshError, match="kind"):
        fm.mesh_shape(box, [fm.Uniform(spacing=2)], kind="volume")


def test_freecad_keeps_running_after_errors():
    with pytest.raises(fm.FuzzyMeshError):
        fm.mesh_shape(open_shell(), [fm.Uniform(spacing=2.0)])
    mesh = fm.mesh_shape(Part.makeBox(10, 10, 10), [fm.Uniform(spacing=2.5)])
    assert len(mesh.elements) > 0


def test_surface_mesh_that_is_not_closed_names_the_face_and_edge():
    """A surface mesh with a free edge, or with an edge in three triangles, is refused with
    the solid, the faces and the CAD edge named (mesher.check_closed_surface)."""
    import numpy as np
    from freecad_fuzzymesh import mesher
    from freecad_fuzzymesh.cad.domain import Domain
    from freecad_fuzzymesh.core.density import SpacingField
    dom = Domain(Part.makeBox(10, 10, 10))
    ns = dom.sample(SpacingField([fm.Uniform(spacing=3.0).to_core()]))
    S, S_face = mesher.surface_mesh(dom, ns)
    mesher.check_closed_surface(dom, ns, S, S_face, 1)          # closed: no error
    with pytest.raises(fm.MeshingError) as err:
        mesher.check_closed_surface(dom, ns, S[1:], S_face[1:], 1)
    msg = str(err.value)
    # the free edges are those of the removed triangle: the face named holds a triangle
    # on one of them
    t0 = set(S[0].tolist())
    near = {int(f) + 1 for t, f in zip(S[1:], S_face[1:]) if len(t0 & set(t.tolist())) == 2}
    assert "solid 1" in msg and "free edge" in msg
    assert any("face %d (Plane" % f in msg for f in near)
    assert "at 3 edge(s)" in msg and "smaller spacing" in msg
    with pytest.raises(fm.MeshingError) as err:
        mesher.check_closed_surface(dom, ns, np.vstack([S, S[:1]]),
                                    np.concatenate([S_face, S_face[:1]]), 1)
    assert "3 triangles" in str(err.value) and "share one mesh edge" in str(err.value)


@pytest.mark.parametrize("div", [12, 25])
def test_a_cone_apex_meshes_or_fails_with_a_meshing_error(div):
    """A cone standing on its apex: the boundary recovery there may run out of rounds; then
    the error names the face (it once failed on its own message: the missing triangles'
    mask was of the surface before the last round's splits, an IndexError)."""
    cone = Part.makeCone(0, 15, 40)
    try:
        mesh = fm.mesh_shape(cone, [fm.Uniform(spacing=cone.BoundBox.DiagonalLength / div)])
    except fm.MeshingError as exc:
        assert "face 1 (Cone" in str(exc), str(exc)
        return
    assert mesh.stats["conforming"]
    assert mesh.quality()["inverted"] == 0
