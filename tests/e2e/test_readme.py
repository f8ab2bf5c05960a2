# SPDX-License-Identifier: LGPL-2.1-or-later
"""The README's scripting example runs as written (the feature-size keyword included)."""
import os
import re

import pytest

FreeCAD = pytest.importorskip("FreeCAD")

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def readme_example():
    text = open(os.path.join(ROOT, "README.md"), encoding="utf-8").read()
    section = text.split("## Scripting API", 1)[1]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_the_scripting_example_runs():
    code = readme_example()
    assert "feature_size=True" in code
    env = {}
    exec(compile(code, "README.md", "exec"), env)
    mesh, obj = env["mesh"], env["obj"]
    assert mesh.element_type == "tetra10" and len(mesh.elements) > 0
    assert mesh.stats["feature_sources"] > 0
    assert obj.FemMesh.NodeCount > 0 and obj.Status.startswith("ok"), obj.Status
    FreeCAD.closeDocument(env["doc"].Name)
