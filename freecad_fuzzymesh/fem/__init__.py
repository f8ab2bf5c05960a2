# SPDX-License-Identifier: LGPL-2.1-or-later
"""FuzzyMesh meshes in the FEM workbench: Fem.FemMesh, groups, analysis helpers."""
