# SPDX-License-Identifier: LGPL-2.1-or-later
"""Every source file names its licence, and the licence file package.xml points to exists."""
import os
import xml.etree.ElementTree as ET

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SPDX = "SPDX-License-Identifier: LGPL-2.1-or-later"
SKIP_DIRS = {".git", "_build", "out", "__pycache__", ".pytest_cache", ".hypothesis"}
SOURCE_EXT = (".py", ".c", ".h", ".sh")
SOURCE_NAMES = ("Makefile", "run")     # .ci/run


def source_files():
    for top, dirs, files in os.walk(ROOT):
        dirs[:] = [d for d in dirs if d not in SKIP_DIRS]
        for name in files:
            if name.endswith(SOURCE_EXT) or name in SOURCE_NAMES:
                yield os.path.join(top, name)


def test_every_source_file_has_the_spdx_line():
    missing = []
    for path in source_files():
        with open(path, encoding="utf-8") as f:
            head = [f.readline() for _ in range(2)]
        if not any(SPDX in line for line in head):
            missing.append(os.path.relpath(path, ROOT))
    assert len(list(source_files())) > 50       # the walk found the package
    assert not missing, "no '%s' line in the first two lines of: %s" % (SPDX, ", ".join(missing))


def test_package_xml_licence_file_exists_and_matches():
    root = ET.parse(os.path.join(ROOT, "package.xml")).getroot()
    ns = {"p": "https://wiki.freecad.org/Package_Metadata"}
    lic = root.find("p:license", ns)
    assert lic is not None, "package.xml has no <license>"
    assert lic.text.strip() == "LGPL-2.1-or-later"
    path = os.path.join(ROOT, lic.get("file"))
    assert os.path.isfile(path), "package.xml names %s, which does not exist" % lic.get("file")
    with open(path, encoding="utf-8") as f:
        text = f.read()
    assert "GNU LESSER GENERAL PUBLIC LICENSE" in text and "Version 2.1" in text
