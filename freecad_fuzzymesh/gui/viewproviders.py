"""View providers of the FuzzyMesh document objects."""
from .icons import icon


class ViewProviderMesh:
    """View provider of the FuzzyMesh mesh object (the FEM mesh display is FreeCAD's own)."""

    def __init__(self, vobj):
        vobj.Proxy = self

    def attach(self, vobj):
        self.Object = vobj.Object

    def getIcon(self):
        return icon("FuzzyMesh_MeshObject")

    def __getstate__(self):
        return None

    def __setstate__(self, state):
        return None

    def dumps(self):
        return None

    def loads(self, state):
        return None


def attach_mesh(vobj):
    if vobj is not None:
        ViewProviderMesh(vobj)
