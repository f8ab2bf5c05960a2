# SPDX-License-Identifier: LGPL-2.1-or-later
"""Make FreeCAD importable from a plain Python (FreeCAD's own: Debian's /usr/bin/python3).

Inside FreeCAD (GUI, freecadcmd) this does nothing.  Outside, ``ensure()`` finds FreeCAD's
library folder and puts it, FreeCAD's Ext folder (PySide shim) and the Mod folders of the
workbenches FuzzyMesh uses (Fem, Part, ...) on sys.path, then imports FreeCAD.
"""
import glob
import os
import sys

from .errors import FuzzyMeshError

LIB_DIRS = ["/usr/lib/freecad/lib", "/usr/lib/freecad-python3/lib", "/usr/local/lib/freecad/lib",
            "/opt/freecad/lib", "/usr/lib64/freecad/lib"]
SHARE_DIRS = ["/usr/share/freecad", "/usr/local/share/freecad", "/opt/freecad"]


def _candidates():
    env = os.environ.get("FREECAD_LIB")
    if env:
        yield env
    yield from LIB_DIRS


def ensure():
    """Import FreeCAD (setting up sys.path first when needed) and return the module."""
    if "FreeCAD" in sys.modules:
        return sys.modules["FreeCAD"]
    for lib in _candidates():
        if os.path.exists(os.path.join(lib, "FreeCAD.so")) and lib not in sys.path:
            sys.path.append(lib)
    try:
        import FreeCAD
    except ImportError as exc:
        raise FuzzyMeshError(
            "FreeCAD is not importable from this Python (%s): run under FreeCAD's Python "
            "(on Debian /usr/bin/python3 with the freecad package installed), or set FREECAD_LIB "
            "to the folder that holds FreeCAD.so" % sys.executable) from exc
    for share in SHARE_DIRS:
        if not os.path.isdir(share):
            continue
        for sub in ["Ext"] + sorted(glob.glob(os.path.join(share, "Mod", "*"))):
            path = sub if os.path.isabs(sub) else os.path.join(share, sub)
            if os.path.isdir(path) and path not in sys.path:
                sys.path.append(path)
        mod = os.path.join(share, "Mod")
        if mod not in sys.path:
            sys.path.append(mod)
    return FreeCAD
