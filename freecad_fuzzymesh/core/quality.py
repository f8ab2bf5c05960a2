"""Element quality measures (first version: dihedral angles, volumes, triangle angles)."""
import numpy as np

from .mesh import TET_EDGES


def tet_volumes(nodes, tets):
    """Signed volumes, positive for SMESH-oriented tetrahedra (see core.mesh)."""
    p = nodes[tets[:, :4]]
    a, b, c = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0], p[:, 3] - p[:, 0]
    return -np.einsum("ij,ij->i", np.cross(a, b), c) / 6.0


def surface_areas(nodes, elems):
    p = nodes[elems]
    if elems.shape[1] == 3:
        return 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    return 0.5 * np.linalg.norm(np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 1]), axis=1)


def tet_dihedral_angles(nodes, tets):
    """(M, 6) interior dihedral angles in degrees, one per edge of TET_EDGES."""
    p = nodes[tets[:, :4]]
    out = np.empty((len(tets), 6))
    for k, (i, j) in enumerate(TET_EDGES):
        o = [m for m in range(4) if m not in (i, j)]
        e = p[:, j] - p[:, i]
        e /= np.linalg.norm(e, axis=1, keepdims=True) + 1e-300
        u = p[:, o[0]] - p[:, i]
        v = p[:, o[1]] - p[:, i]
        u -= np.einsum("ij,ij->i", u, e)[:, None] * e
        v -= np.einsum("ij,ij->i", v, e)[:, None] * e
        cosang = np.einsum("ij,ij->i", u, v) / (np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1) + 1e-300)
        out[:, k] = np.degrees(np.arccos(np.clip(cosang, -1, 1)))
    return out


def triangle_angles(nodes, tris):
    p = nodes[tris[:, :3]]
    out = np.empty((len(tris), 3))
    for k in range(3):
        a = p[:, (k + 1) % 3] - p[:, k]
        b = p[:, (k + 2) % 3] - p[:, k]
        c = np.einsum("ij,ij->i", a, b) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1) + 1e-300)
        out[:, k] = np.degrees(np.arccos(np.clip(c, -1, 1)))
    return out


def summary(mesh):
    el = mesh.corner_elements()
    if mesh.is_solid:
        vol = tet_volumes(mesh.nodes, el)
        dih = tet_dihedral_angles(mesh.nodes, el)
        dmin = dih.min(axis=1)
        return {"elements": len(el), "min_dihedral_deg": float(dih.min()),
                "p1_dihedral_deg": float(np.percentile(dmin, 1)),
                "max_dihedral_deg": float(dih.max()), "inverted": int((vol <= 0).sum())}
    ang = triangle_angles(mesh.nodes, el) if el.shape[1] == 3 else None
    out = {"elements": len(el)}
    if ang is not None:
        out.update(min_angle_deg=float(ang.min()), max_angle_deg=float(ang.max()))
    return out
