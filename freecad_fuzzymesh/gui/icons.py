# SPDX-License-Identifier: LGPL-2.1-or-later
"""Paths of the SVG icons in resources/icons."""
import os

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ICONS = os.path.join(ROOT, "resources", "icons")


def icon(name):
    return os.path.join(ICONS, name + ".svg")


def pattern_icon(pattern_type):
    """The icon of a pattern type, as its declaration names it (``registry``)."""
    from .. import registry
    decl = registry.get(pattern_type)
    return icon(decl.icon if decl is not None else "FuzzyMesh_PatternHole")
