"""FuzzyMesh meshes in the FEM workbench: Fem.FemMesh, groups, analysis helpers."""
