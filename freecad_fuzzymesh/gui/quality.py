# SPDX-License-Identifier: LGPL-2.1-or-later
"""Quality view: the mesh coloured by element quality, and a histogram dialog.

The measure is the smallest dihedral angle of each tetrahedron, or the smallest corner angle
of each triangle or quad (``core.quality``), on the corner nodes.  Each node takes the worst
value of the elements round it, so the colour runs from red (at or below ``BAD`` degrees)
through yellow to green (at or above ``GOOD``), and FreeCAD interpolates it over the faces.
"""
import numpy as np

import FreeCAD

from ..core import quality as cq

translate = FreeCAD.Qt.translate

# degrees: (bad, good) of the smallest dihedral angle of a tet / corner angle of a surface element
LIMITS = {"solid": (5.0, 40.0), "surface": (15.0, 60.0)}

# names (document, object) of the meshes now coloured (the NodeColor property cannot be read)
COLOURED = {}


def mesh_arrays(femmesh):
    """(node ids, nodes (N,3), elements (M,k) 0-based corner nodes, "solid" | "surface")."""
    table = femmesh.Nodes              # a fresh dict at every access: read it once
    ids = sorted(table)
    nodes = np.array([tuple(table[i]) for i in ids], dtype=np.float64).reshape(-1, 3)
    index = {nid: k for k, nid in enumerate(ids)}
    if femmesh.VolumeCount:
        rows = [femmesh.getElementNodes(v)[:4] for v in femmesh.Volumes]
        kind = "solid"
    else:
        rows = []
        for f in femmesh.Faces:
            n = femmesh.getElementNodes(f)
            rows.append(n[:3] if len(n) in (3, 6) else n[:4])
        kind = "surface"
    blocks = []
    for k in sorted({len(r) for r in rows}, reverse=True):    # quads, then triangles
        blocks.append(np.array([[index[i] for i in r] for r in rows if len(r) == k],
                               dtype=np.int64).reshape(-1, k))
    el = blocks[0] if len(blocks) == 1 else blocks if blocks else np.zeros((0, 4), np.int64)
    return np.array(ids, dtype=np.int64), nodes, el, kind


def corner_blocks(mesh):
    """The corner connectivity of a core Mesh for these functions: one array, or a list of
    them for a mixed quad/triangle mesh."""
    blocks = [b.astype(np.int64) for b in mesh.corner_blocks()]
    return blocks[0] if len(blocks) == 1 else blocks


def element_quality(nodes, elements, kind):
    """Per-element smallest angle in degrees (dihedral for tets, corner for surfaces);
    *elements* may be a list of arrays (quads and triangles), taken in that order."""
    if isinstance(elements, (list, tuple)):
        return np.concatenate([element_quality(nodes, e, kind) for e in elements] or
                              [np.zeros(0)])
    if len(elements) == 0:
        return np.zeros(0)
    if kind == "solid":
        return cq.tet_dihedral_angles(nodes, elements).min(axis=1)
    if elements.shape[1] == 3:
        return cq.triangle_angles(nodes, elements).min(axis=1)
    return cq.quad_angles(nodes, elements).min(axis=1)


def node_quality(n_nodes, elements, values):
    """Each node's worst (smallest) value over the elements round it (inf where none);
    *elements* may be a list of arrays, with *values* in the same order."""
    out = np.full(n_nodes, np.inf)
    start = 0
    for el in (elements if isinstance(elements, (list, tuple)) else [elements]):
        np.minimum.at(out, el.ravel(), np.repeat(values[start:start + len(el)], el.shape[1]))
        start += len(el)
    return out


def quality_colours(values, bad, good):
    """RGB rows: red at or below *bad*, yellow half-way, green at or above *good*."""
    t = np.clip((np.asarray(values, dtype=np.float64) - bad) / (good - bad), 0.0, 1.0)
    r = np.clip(2.0 - 2.0 * t, 0.0, 1.0)
    g = np.clip(2.0 * t, 0.0, 1.0)
    return np.column_stack([r, g, np.zeros_like(t)])


def measure_name(kind):
    return (translate("FuzzyMesh", "smallest dihedral angle (deg)") if kind == "solid"
            else translate("FuzzyMesh", "smallest corner angle (deg)"))


def colour_by_quality(mesh_obj, mesh=None, highlight=()):
    """Colour the nodes of *mesh_obj* by quality; return (element values, kind).

    *mesh* is the ``core.mesh.Mesh`` stored in it when at hand (saves reading the FemMesh);
    with it, elements with a non-positive Jacobian (``fem.analysis``'s check) are red whatever
    their angles.  *highlight*: FemMesh element ids to show red as well (a solver's report)."""
    if mesh is not None:
        ids = np.arange(1, len(mesh.nodes) + 1)
        nodes, el = mesh.nodes, corner_blocks(mesh)
        kind = "solid" if mesh.is_solid else "surface"
    else:
        ids, nodes, el, kind = mesh_arrays(mesh_obj.FemMesh)
    q = element_quality(nodes, el, kind)
    nq = node_quality(len(nodes), el, q)
    used = np.isfinite(nq)
    bad, good = LIMITS[kind]
    red = _red_nodes(mesh_obj, mesh, highlight, ids)
    nq[red] = bad - 1.0
    rgb = quality_colours(nq[used], bad, good)
    vobj = mesh_obj.ViewObject
    if vobj is not None:
        vobj.NodeColor = {int(i): tuple(float(c) for c in col)
                          for i, col in zip(ids[used].tolist(), rgb.tolist())}
        COLOURED[(mesh_obj.Document.Name, mesh_obj.Name)] = int(used.sum())
    return q, kind


def _red_nodes(mesh_obj, mesh, highlight, ids):
    """Indices (into *ids*) of the nodes of elements with a non-positive Jacobian and of the
    elements *highlight*."""
    index = {int(n): k for k, n in enumerate(ids.tolist())}
    out = set()
    if mesh is not None:
        from ..fem.analysis import nonpositive_jacobian_elements
        for e in mesh.elements[nonpositive_jacobian_elements(mesh)].tolist():
            out.update(e)
    fem = mesh_obj.FemMesh if highlight else None
    for eid in highlight:
        out.update(index[n] for n in fem.getElementNodes(int(eid)) if n in index)
    return np.array(sorted(out), dtype=np.int64)


def coloured_nodes(mesh_obj):
    """How many nodes of *mesh_obj* carry quality colours (0: plain)."""
    return COLOURED.get((mesh_obj.Document.Name, mesh_obj.Name), 0)


def reset_colours(mesh_obj):
    COLOURED.pop((mesh_obj.Document.Name, mesh_obj.Name), None)
    if mesh_obj.ViewObject is not None:
        mesh_obj.ViewObject.resetNodeColor()


def histogram_png(values, kind, path, title=None):
    """A histogram of the element measure, written to *path* (PNG) with matplotlib (Agg)."""
    import matplotlib
    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    bad, good = LIMITS[kind]
    fig = Figure(figsize=(5.6, 3.4), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(111)
    values = np.asarray(values, dtype=np.float64)
    hi = 70.6 if kind == "solid" else 90.0
    bins = np.linspace(0.0, max(hi, float(values.max()) if len(values) else hi), 36)
    counts, edges, patches = ax.hist(values, bins=bins, edgecolor="white", linewidth=0.5)
    mids = 0.5 * (edges[:-1] + edges[1:])
    for p, c in zip(patches, quality_colours(mids, bad, good)):
        p.set_facecolor(tuple(c))
    ax.set_xlabel(measure_name(kind))
    ax.set_ylabel(translate("FuzzyMesh", "elements"))
    if len(values):
        ax.axvline(values.min(), color="k", linestyle=":", linewidth=1)
        ax.set_title(title or translate("FuzzyMesh", "{} elements, smallest {:.1f}, mean {:.1f}")
                     .format(len(values), values.min(), values.mean()), fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    return path


def show_histogram(mesh_obj, values=None, kind=None, parent=None):
    """Open a dialog with the quality histogram of *mesh_obj*; return the dialog."""
    import os
    import tempfile
    from PySide import QtGui
    import FreeCADGui
    if values is None:
        ids, nodes, el, kind = mesh_arrays(mesh_obj.FemMesh)
        values = element_quality(nodes, el, kind)
    path = os.path.join(tempfile.mkdtemp(prefix="fuzzymesh_"), "quality.png")
    histogram_png(values, kind, path, None)
    dlg = QtGui.QDialog(parent or FreeCADGui.getMainWindow())
    dlg.setWindowTitle(translate("FuzzyMesh", "Mesh quality: {}").format(mesh_obj.Label))
    lay = QtGui.QVBoxLayout(dlg)
    label = QtGui.QLabel()
    label.setPixmap(QtGui.QPixmap(path))
    lay.addWidget(label)
    box = QtGui.QDialogButtonBox(QtGui.QDialogButtonBox.Close)
    box.rejected.connect(dlg.close)
    lay.addWidget(box)
    dlg.image_path = path
    dlg.show()
    return dlg
