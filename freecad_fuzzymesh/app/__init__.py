# SPDX-License-Identifier: LGPL-2.1-or-later
"""FuzzyMesh document objects (no FreeCADGui import here)."""
