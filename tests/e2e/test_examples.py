# SPDX-License-Identifier: LGPL-2.1-or-later
"""The paper's examples (section 4, Figs. 11-14) run at reduced size as scripts.

Each example builds its geometry in FreeCAD, meshes it and prints its figures; the test runs
it as a subprocess, the way a user runs it, and reads those figures back.
"""
import os
import re
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
EXAMPLES = os.path.join(ROOT, "examples")


def run(script, *args):
    r = subprocess.run([sys.executable, os.path.join(EXAMPLES, script), *args], cwd=ROOT,
                       capture_output=True, text=True, timeout=240)
    assert r.returncode == 0, r.stdout + r.stderr
    return r.stdout


def figures(out):
    m = re.search(r"^nodes (\d+), elements (\d+) \((\w+)\)", out, re.M)
    assert m, out
    return int(m.group(1)), int(m.group(2)), m.group(3)


@pytest.mark.parametrize("script, paper_fig", [("piston_head.py", "Fig. 11"),
                                               ("turbine_blade.py", "Fig. 12"),
                                               ("cracked_plate.py", "Fig. 13")])
def test_solid_example_reduced(script, paper_fig, tmp_path):
    png = str(tmp_path / "mesh.png")
    out = run(script, "--reduced", "-o", str(tmp_path / "mesh.inp"), "--png", png)
    nodes, elements, etype = figures(out)
    assert nodes > 100 and elements > nodes, out
    assert etype == "tetra4"
    assert paper_fig in out
    assert int(re.search(r"inverted (\d+)", out).group(1)) == 0, out
    # quality: the optimiser's targets (min dihedral >= 18 deg, min SICN >= 0.30, BENCHMARKS
    # "Quality") for every element it can move, i.e. with a node off the boundary; an element
    # with all four nodes on the boundary keeps the shape the surface mesh gives it (the
    # optimiser moves no boundary node): the README's examples section gives it SICN >= 0.15
    q = re.search(r"quality inside: min dihedral ([\d.]+) deg, min SICN ([\d.]+) .*on the "
                  r"boundary: min dihedral ([\d.]+) deg, min SICN ([\d.]+)", out)
    assert q, out
    assert float(q.group(1)) >= 18.0 and float(q.group(2)) >= 0.30, q.group(0)
    assert float(q.group(4)) >= 0.15, q.group(0)
    # volume: the boundary nodes lie on the CAD faces and the elements fill the solid, so the
    # mesh volume differs from the CAD's by the chordal gap between the boundary triangles
    # and the faces (its 3/4-of-the-centroid rule is exact for faces quadratic over a
    # triangle; a quarter of the segments' volume covers triangles large against the
    # curvature), plus the reference's own error; exact (rounding) for planar faces
    v = re.search(r"volume: .*\(([-+\d.]+) %\), chordal gap ([-+\d.]+) % \(of segments "
                  r"([\d.]+) %, reference within ([\d.]+) %\)", out)
    assert v, out
    dv, gap, seg, ref = (float(v.group(k)) for k in range(1, 5))
    assert abs(dv - gap) <= 0.25 * seg + ref + 1e-3, v.group(0)
    assert re.search(r"times: nodes [\d.]+ s, elements [\d.]+ s, total [\d.]+ s", out)
    text = open(str(tmp_path / "mesh.inp")).read()
    assert "TYPE=C3D4" in text
    with open(png, "rb") as f:
        assert f.read(8) == b"\x89PNG\r\n\x1a\n"


def test_cracked_plate_keeps_the_cracks_open():
    """No element joins the two faces of a crack, and the crack-tip patterns make the mesh
    several times finer than the uniform base alone."""
    out = run("cracked_plate.py", "--reduced")
    nodes, _, _ = figures(out)
    assert int(re.search(r"elements bridging a crack: (\d+)", out).group(1)) == 0, out
    base_only = 1.2 * 120 * 60 * 20 / 8.0 ** 3           # uniform spacing 8 mm, about
    assert nodes > 2 * base_only, out


def test_bellows_reduced():
    """Fig. 14, by examples/bellows.py (its spacing argument gives the reduced size)."""
    out = run("bellows.py", "8")
    m = re.search(r"nodes (\d+), elements (\d+) \((\w+)\)", out)
    assert m, out
    assert int(m.group(1)) > 100 and int(m.group(2)) > 100 and m.group(3) == "quad4"
    assert "Fig. 14" in out
    assert float(re.search(r"scaled Jacobian min ([\d.]+)", out).group(1)) > 0.3
