# SPDX-License-Identifier: LGPL-2.1-or-later
"""package.xml as FreeCAD's Addon Manager reads it: an SPDX licence, a version, a date, the
lowest FreeCAD version, an icon that exists, and a workbench entry whose class InitGui.py
registers."""
import os
import re
import xml.etree.ElementTree as ET

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
NS = {"p": "https://wiki.freecad.org/Package_Metadata"}


def _root():
    return ET.parse(os.path.join(ROOT, "package.xml")).getroot()


def _version(text):
    return tuple(int(x) for x in text.strip().split("."))


def test_package_metadata():
    root = _root()
    assert root.tag == "{%s}package" % NS["p"] and root.get("format") == "1"
    assert root.find("p:name", NS).text == "FuzzyMesh"
    assert re.fullmatch(r"\d+\.\d+\.\d+", root.find("p:version", NS).text.strip())
    assert re.fullmatch(r"\d{4}-\d{2}-\d{2}", root.find("p:date", NS).text.strip())
    assert root.find("p:license", NS).text.strip() == "LGPL-2.1-or-later"
    assert root.find("p:maintainer", NS).get("email")
    assert _version(root.find("p:freecadmin", NS).text) == (0, 20, 0)
    icon = root.find("p:icon", NS).text.strip()
    assert os.path.isfile(os.path.join(ROOT, icon)), icon


def test_workbench_entry_matches_initgui():
    wb = _root().find("p:content/p:workbench", NS)
    assert wb is not None
    classname = wb.find("p:classname", NS).text.strip()
    with open(os.path.join(ROOT, "InitGui.py"), encoding="utf-8") as f:
        assert "class %s(" % classname in f.read()
    assert os.path.isfile(os.path.join(ROOT, wb.find("p:icon", NS).text.strip()))
    assert os.path.isdir(os.path.join(ROOT, wb.find("p:subdirectory", NS).text.strip()))
    assert _version(wb.find("p:freecadmin", NS).text) == (0, 20, 0)
    deps = {(d.get("type"), d.text) for d in wb.findall("p:depend", NS)}
    assert {("internal", "Fem"), ("internal", "Part"), ("python", "numpy")} <= deps
