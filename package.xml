<?xml version="1.0" encoding="UTF-8" standalone="no" ?>
<package format="1" xmlns="https://wiki.freecad.org/Package_Metadata">
  <name>FuzzyMesh</name>
  <description>Finite-element meshes by fuzzy node patterns: local refinement placed by picking geometry, tetrahedra and all-quad shells for the FEM workbench and CalculiX.</description>
  <version>0.2.0</version>
  <date>2026-12-17</date>
  <maintainer email="dev@fuzzymesh.invalid">FuzzyMesh developers</maintainer>
  <license file="LICENSE">LGPL-2.1-or-later</license>
  <icon>resources/icons/FuzzyMesh_Workbench.svg</icon>
  <freecadmin>0.20.0</freecadmin>
  <pythonmin>3.8</pythonmin>
  <tag>FEM</tag>
  <tag>mesh</tag>
  <tag>CalculiX</tag>
  <content>
    <workbench>
      <name>FuzzyMesh</name>
      <classname>FuzzyMeshWorkbench</classname>
      <subdirectory>./</subdirectory>
      <icon>resources/icons/FuzzyMesh_Workbench.svg</icon>
      <freecadmin>0.20.0</freecadmin>
      <depend type="internal">Fem</depend>
      <depend type="internal">Part</depend>
      <depend type="python">numpy</depend>
      <depend type="python">scipy</depend>
      <depend type="python" optional="true">openmesh</depend>
    </workbench>
  </content>
</package>
