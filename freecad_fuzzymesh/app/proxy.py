# SPDX-License-Identifier: LGPL-2.1-or-later
"""What every FuzzyMesh document-object proxy shares: adding properties, pickling, restore."""
import FreeCAD


def add_property(obj, typ, name, group, doc, value=None):
    """Add property *name* unless the object has it (restored files keep their values)."""
    if name not in obj.PropertiesList:
        obj.addProperty(typ, name, group, doc)
        if value is not None:
            setattr(obj, name, value)


class ProxyBase:
    """Subclasses set ``Type``, implement ``add_properties(obj)`` and name the view-provider
    attach function of ``gui.viewproviders`` in ``view_provider``."""

    Type = None
    view_provider = None

    # FreeCAD 0.20 pickles proxies through __getstate__/__setstate__, 1.x through dumps/loads
    def __getstate__(self):
        return {"Type": self.Type}

    def __setstate__(self, state):
        return None

    def dumps(self):
        return self.__getstate__()

    def loads(self, state):
        return None

    def onDocumentRestored(self, obj):
        self.add_properties(obj)
        if FreeCAD.GuiUp and self.view_provider:   # a file saved without the GUI has none
            from ..gui import viewproviders
            viewproviders.ensure_attached(obj, getattr(viewproviders, self.view_provider))
