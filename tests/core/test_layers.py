# SPDX-License-Identifier: LGPL-2.1-or-later
"""The package's layers hold: its imports, read with ast (nothing is imported here).

  core/   imports neither FreeCAD (nor Part, Fem, Qt ...) nor another layer of the package
          (``errors`` is shared by all layers)
  cad/    does not import app/ or gui/
  app/, fem/  import gui/ only inside an ``if FreeCAD.GuiUp`` block
  no import cycles among the package's modules (a GuiUp-guarded import of gui/ excepted:
  it is how a document object gets its view provider)
"""
import ast
import os

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PKG = "freecad_fuzzymesh"
# FreeCAD's own modules and what only comes with it
FREECAD_MODULES = {"FreeCAD", "FreeCADGui", "Part", "Fem", "FemGui", "Mesh", "MeshPart",
                   "ObjectsFem", "femtools", "femmesh", "femsolver", "femobjects", "femtaskpanels",
                   "femguiobjects", "PySide", "PySide2", "PySide6", "pivy", "Import", "Draft"}
SHARED = {PKG + ".errors"}


def package_modules(root=ROOT):
    """dict module name -> source text of every .py file of the package."""
    out = {}
    for d, dirs, files in os.walk(os.path.join(root, PKG)):
        dirs[:] = [x for x in dirs if not x.startswith(("_", "."))]
        for f in files:
            if f.endswith(".py"):
                path = os.path.join(d, f)
                name = os.path.relpath(path, root)[:-3].replace(os.sep, ".")
                if name.endswith(".__init__"):
                    name = name[:-len(".__init__")]
                with open(path, encoding="utf-8") as fh:
                    out[name] = (fh.read(), f == "__init__.py")
    return out


def _gui_guard(test):
    """Whether an ``if`` test asks for FreeCAD.GuiUp."""
    return any(isinstance(n, ast.Attribute) and n.attr == "GuiUp" for n in ast.walk(test))


def imports(name, source, is_package, known):
    """(imported module, line, under a GuiUp guard) for every import statement of a module,
    relative imports resolved; ``from pkg import sub`` names the submodule."""
    out = []

    def visit(node, guarded):
        if isinstance(node, ast.If):
            g = guarded or _gui_guard(node.test)
            for child in node.body:
                visit(child, g)
            for child in node.orelse:
                visit(child, guarded)
            return
        if isinstance(node, ast.Import):
            out.extend((a.name, node.lineno, guarded) for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".") if is_package else name.split(".")[:-1]
                base = base[:len(base) - (node.level - 1)]
                full = ".".join(base + ([node.module] if node.module else []))
            else:
                full = node.module
            subs = [full + "." + a.name for a in node.names if full + "." + a.name in known]
            if len(subs) < len(node.names):
                out.append((full, node.lineno, guarded))
            out.extend((s, node.lineno, guarded) for s in subs)
        for child in ast.iter_child_nodes(node):
            visit(child, guarded)

    visit(ast.parse(source), False)
    return out


def _layer(module):
    """"core", "cad", ... for a module of a layer; the module's own name at the top level."""
    parts = module.split(".")
    return parts[1] if parts[0] == PKG and len(parts) > 1 else ""


def violations(modules):
    """Messages for every import that breaks a layer rule, and every import cycle."""
    bad = []
    graph = {m: set() for m in modules}
    for m, (src, is_pkg) in sorted(modules.items()):
        layer = _layer(m)
        for target, line, guarded in imports(m, src, is_pkg, modules):
            top = target.split(".")[0]
            internal = top == PKG
            tlayer = _layer(target)
            where = "%s:%d imports %s" % (m, line, target)
            if layer == "core":
                if top in FREECAD_MODULES:
                    bad.append(where + " (core/ must run without FreeCAD)")
                elif internal and tlayer != "core" and target not in SHARED:
                    bad.append(where + " (core/ imports no other layer)")
            if layer == "cad" and tlayer in ("app", "gui"):
                bad.append(where + " (cad/ must not import app/ or gui/)")
            if layer in ("app", "fem") and not guarded and (tlayer == "gui" or top == "FreeCADGui"):
                bad.append(where + " (%s/ imports gui/ only under FreeCAD.GuiUp)" % layer)
            if internal and target in modules and target != m \
                    and not (guarded and tlayer == "gui"):
                graph[m].add(target)
    for cycle in _cycles(graph):
        bad.append("import cycle: " + " -> ".join(cycle + [cycle[0]]))
    return bad


def _cycles(graph):
    """The strongly connected components of more than one module (Tarjan), each as a list."""
    index, low, stack, on, comps = {}, {}, [], set(), []
    counter = [0]

    def strong(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                comps.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            strong(v)
    return comps


def test_the_package_keeps_its_layers():
    modules = package_modules()
    assert PKG + ".core.mesh" in modules and PKG + ".mesher" in modules
    assert violations(modules) == []


def test_the_walker_sees_real_imports():
    modules = package_modules()
    found = {t for t, _, _ in imports(PKG + ".mesher", *modules[PKG + ".mesher"], modules)}
    assert PKG + ".cad.domain" in found          # a function-level relative import
    assert "numpy" in found


@pytest.mark.parametrize("name, source, expect", [
    (PKG + ".core.fake", "import FreeCAD\n", "core/ must run without FreeCAD"),
    (PKG + ".core.fake", "def f():\n    import Part\n", "core/ must run without FreeCAD"),
    (PKG + ".core.fake", "from ..fem import femmesh\n", "core/ imports no other layer"),
    (PKG + ".core.fake", "from .. import patterns\n", "core/ imports no other layer"),
    (PKG + ".cad.fake", "from ..app.patternobject import make_pattern\n", "cad/ must not import"),
    (PKG + ".cad.fake", "from ..gui import icons\n", "cad/ must not import"),
    (PKG + ".app.fake", "from ..gui import viewproviders\n", "only under FreeCAD.GuiUp"),
    (PKG + ".app.fake", "import FreeCADGui\n", "only under FreeCAD.GuiUp"),
])
def test_a_violation_is_reported(name, source, expect):
    modules = package_modules()
    modules[name] = (source, False)
    assert any(expect in v for v in violations(modules)), violations(modules)


def test_a_guarded_gui_import_is_allowed():
    modules = package_modules()
    modules[PKG + ".app.fake"] = ("import FreeCAD\nif FreeCAD.GuiUp:\n"
                                  "    from ..gui import viewproviders\n", False)
    assert violations(modules) == violations(package_modules())


def test_a_cycle_is_reported():
    modules = package_modules()
    modules[PKG + ".fake_a"] = ("def f():\n    from . import fake_b\n", False)
    modules[PKG + ".fake_b"] = ("from . import fake_a\n", False)
    assert any("import cycle" in v and "fake_a" in v and "fake_b" in v
               for v in violations(modules))
