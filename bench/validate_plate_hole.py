# SPDX-License-Identifier: LGPL-2.1-or-later
"""Plate with a hole in tension: the stress concentration factor from CalculiX on FuzzyMesh
meshes against Heywood's finite-width formula (docs/validation.md).

A quarter of a plate, length 2 L, width W, thickness t, with a central hole of diameter d,
pulled by a stress sigma on its ends: symmetry on x = 0 and y = 0, one point held in z, the
tension as a negative pressure on the end x = L.  The largest stress is sigma_xx at the
hole's rim on x = 0; with the net-section stress sigma_net = sigma W / (W - d),

    Kt = sigma_max / sigma_net,   Heywood: Kt = 2 + (1 - d / W) ** 3

Heywood's formula is a plane-stress result; in the 3-D plate sigma_xx along the rim line
varies through the thickness (a little higher at mid-plane, lower at the faces), and its
thickness average is the plane-stress value.  So Kt is taken from the average of sigma_xx
over the rim line (CalculiX's nodal stresses, trapezoidal rule in z); "Kt mid" is the
largest nodal value, for reference.
Two families of quadratic (tetra10) meshes: a uniform spacing h, and a coarser uniform base
with a Hole pattern graded from a fine rim spacing.  For each mesh the script prints nodes,
Kt and its error against Heywood, and, per family, the fewest nodes that came within 2 %.

    /usr/bin/python3 bench/validate_plate_hole.py            # the table of docs/validation.md
    /usr/bin/python3 bench/validate_plate_hole.py --quick    # two meshes per family
"""
import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _provenance import table  # noqa: E402

L, W, T, D = 50.0, 40.0, 2.0, 10.0        # half length, width, thickness, hole diameter (mm)
SIGMA, E, NU = 10.0, 210000.0, 0.3
UNIFORM = (2.0, 1.4, 1.0, 0.7)
HOLE = ((3.0, 0.8), (3.0, 0.5), (3.0, 0.35), (3.0, 0.25))    # (base spacing, rim spacing)
HOLE_EXTENT = 10.0


def heywood(d=D, w=W):
    return 2.0 + (1.0 - d / w) ** 3


def quarter_plate():
    from freecad_fuzzymesh import freecad_env
    FreeCAD = freecad_env.ensure()
    import Part
    box = Part.makeBox(L, W / 2, T)
    return box.cut(Part.makeCylinder(D / 2, T, FreeCAD.Vector(0, 0, 0))).Solids[0]


def faces(shape):
    """Sub-element names of the symmetry faces, the loaded end and the hole wall."""
    out = {"SymX": [], "SymY": [], "End": [], "Rim": []}
    for i, f in enumerate(shape.Faces):
        c, name = f.CenterOfMass, "Face%d" % (i + 1)
        if type(f.Surface).__name__ == "Cylinder":
            out["Rim"].append(name)
        elif abs(c.x) < 1e-9:
            out["SymX"].append(name)
        elif abs(c.y) < 1e-9:
            out["SymY"].append(name)
        elif abs(c.x - L) < 1e-9:
            out["End"].append(name)
    assert all(out.values()), out
    return out


DECK = """\
*NSET, NSET=Hold
{hold}
*MATERIAL, NAME=Steel
*ELASTIC
{E}, {NU}
*SOLID SECTION, ELSET=Eall, MATERIAL=Steel
*STEP
*STATIC
*BOUNDARY
SymX, 1, 1
SymY, 2, 2
Hold, 3, 3
*DLOAD
End, P, {P}
*NODE FILE, NSET=RimX
S
*END STEP
"""


def solve(mesh, shape, workdir):
    """Kt of one mesh: write the .inp with the groups, run CalculiX, read sigma_xx on the
    rim's nodes at x = 0."""
    from freecad_fuzzymesh.fem import groups as fg
    named = faces(shape)
    groups = fg.mesh_groups(mesh, shape, named)
    rim_nodes = groups["Rim"][1]
    on_x0 = rim_nodes[np.abs(mesh.nodes[rim_nodes, 0]) < 1e-6]
    groups["RimX"] = (np.zeros(0, np.int32), on_x0)
    hold = int(np.argmin(np.linalg.norm(mesh.nodes - [L, W / 2, 0.0], axis=1)))
    inp = os.path.join(workdir, "plate.inp")
    mesh.to_femmesh().write(inp)
    with open(inp, "a") as f:
        f.write(fg.inp_text(mesh, groups, inp))
        f.write(DECK.format(hold=hold + 1, E=E, NU=NU, P=-SIGMA))
    env = dict(os.environ, OMP_NUM_THREADS="1")
    ccx = shutil.which("ccx") or "/usr/bin/ccx"
    t = time.perf_counter()
    r = subprocess.run([ccx, "plate"], cwd=workdir, capture_output=True, text=True, env=env)
    t_ccx = time.perf_counter() - t
    if r.returncode != 0 or "Job finished" not in r.stdout:
        raise RuntimeError("CalculiX failed in %s:\n%s" % (workdir, r.stdout[-1500:]))
    stress = frd_stresses(os.path.join(workdir, "plate.frd"))
    z = np.array([mesh.nodes[n - 1, 2] for n in stress])
    sxx = np.array([s[0] for s in stress.values()])
    order = np.argsort(z)
    z, sxx = z[order], sxx[order]
    mean = np.sum(0.5 * (sxx[1:] + sxx[:-1]) * np.diff(z)) / (z[-1] - z[0])
    sigma_net = SIGMA * W / (W - D)
    return mean / sigma_net, sxx.max() / sigma_net, t_ccx


def frd_stresses(path):
    """{node: (sxx, syy, szz, sxy, syz, szx)} of the STRESS block of a CalculiX .frd file
    (nodal values, extrapolated from the integration points and averaged)."""
    out, inside = {}, False
    with open(path) as f:
        for line in f:
            if line.startswith(" -4"):
                inside = line.split()[1] == "STRESS"
                continue
            if inside and line.startswith(" -3"):
                inside = False
            if inside and line.startswith(" -1"):
                node = int(line[3:13])
                out[node] = tuple(float(line[13 + 12 * k:25 + 12 * k]) for k in range(6))
    return out


def run(family, settings):
    import freecad_fuzzymesh as fm
    shape = quarter_plate()
    rim = [e for e in shape.Edges if hasattr(e.Curve, "Radius")][0]
    rows = []
    for s in settings:
        if family == "uniform":
            pats, label = [fm.Uniform(s)], "h = %g" % s
        else:
            base, fine = s
            pats = [fm.Uniform(base), fm.Hole(rim, spacing=fine, extent=HOLE_EXTENT, depth=T)]
            label = "h = %g, rim %g" % (base, fine)
        t = time.perf_counter()
        # the patterns alone: the study compares them (the geometry's pattern would give the
        # 2 mm plate two element layers through its thickness at every spacing)
        mesh = fm.mesh_shape(shape, pats, kind="solid", order=2, smoothing=5,
                             feature_size=False)
        t_mesh = time.perf_counter() - t
        work = tempfile.mkdtemp(prefix="fuzzymesh_kt_")
        try:
            kt, kt_max, t_ccx = solve(mesh, shape, work)
        finally:
            shutil.rmtree(work, ignore_errors=True)
        err = 100.0 * (kt / heywood() - 1.0)
        rows.append((family, label, len(mesh.nodes), len(mesh.elements), kt, err, kt_max,
                     t_mesh, t_ccx))
        print("| %-7s | %-17s | %7d | %7d | %.3f | %+6.2f %% | %.3f | %5.1f s | %5.1f s |"
              % rows[-1])
        sys.stdout.flush()
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="two meshes per family")
    args = ap.parse_args(argv)
    uni, hole = (UNIFORM[:2], HOLE[:2]) if args.quick else (UNIFORM, HOLE)
    print(table("Plate with a hole in tension, CalculiX against Heywood"))
    print("plate 2x%g x %g x %g mm, hole d = %g mm (d/W = %.2f): Heywood Kt = %.4f"
          % (L, W, T, D, D / W, heywood()))
    print("| mesh    | pattern           |   nodes | tetra10 |  Kt   |  error   | Kt mid  "
          "|  mesh   |  ccx    |")
    print("|---------|-------------------|--------:|--------:|------:|---------:|--------:"
          "|--------:|--------:|")
    rows = run("uniform", uni) + run("hole", hole)
    for fam in ("uniform", "hole"):
        ok = [r for r in rows if r[0] == fam and abs(r[5]) <= 2.0]
        if ok:
            best = min(ok, key=lambda r: r[2])
            print("%s: %d nodes for 2 %% (%s)" % (fam, best[2], best[1]))
        else:
            print("%s: no mesh within 2 %%" % fam)


if __name__ == "__main__":
    main()
