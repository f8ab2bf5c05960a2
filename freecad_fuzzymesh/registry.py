# SPDX-License-Identifier: LGPL-2.1-or-later
"""The pattern registry: every node pattern type declared once.

A declaration (``PatternType``) says what the rest of the package needs to know of a type:

    name        the type's name ("Hole"): the class name of the scripting API, the ``type``
                of its JSON form, the PatternType of its document object, the CLI's word
    cls         the scripting API class (``patterns.Pattern`` subclass); its ``to_core()`` builds
                the core numerics (``core.patterns``, ``core.sizefield``, ...)
    placed_on   what it is anchored on: some of "vertex", "edge", "face", "point", "box"
                (a box, sphere or cylinder solid), "domain" (the whole domain), "shape" (the
                geometry itself, measured), "result" (a solved analysis)
    parameters  its ``Parameter``s: keyword, kind, default, document property, help, unit
    keys        the keys of its JSON form that no parameter holds, all required (a result
                pattern's estimate, "data")
    icon        the icon's name in resources/icons (without .svg)
    pick        what the user is asked to pick in the 3-D view
    fits        callable(element) -> bool: whether a picked Part element can anchor it
    make        callable(anchor, values) -> pattern, when the keywords are not the class's
                own (the default: ``cls(anchor, **values)``); for a type not placed on picked
                geometry the anchor is what it is made from (its *source*)

A type whose NodePattern object is not placed on picked geometry (``placed_on`` "result":
no Reference) is made from a source instead and keeps in the object what its parameters do
not hold:

    source      what it is made from, for messages ("a solved analysis")
    default_source  callable(mesh_obj) -> source when none is given (the analysis the mesh
                object is in), or None
    properties  its further document properties (``Property``: the estimate's file)
    save        callable(obj, pattern): writes those into the object
    load        callable(obj, values) -> pattern: the pattern from the object (*values*: the
                keywords its parameters' properties hold)
    describe    callable(obj) -> str: its line in the mesh panel's pattern list

The API (``patterns.PATTERN_TYPES``, the package's exports), the NodePattern document
object (``app.patternobject``), the pattern task panel, the CLI and the JSON reader
(``patterns.pattern_from_dict``) read these declarations.  A new type is one module that
defines its class and calls ``declare``, plus its name in ``MODULES``.  ``featurepattern``
(the geometry's pattern, placed on the shape) and ``resultpattern`` (a solved analysis's,
placed on its result) are the examples.
"""
import collections
import importlib

from .core import patterns as _core
from .errors import InputError

# the modules that declare pattern types, in the order the lists show them
MODULES = ("patterns", "featurepattern", "resultpattern")

REQUIRED = object()      # the default of a parameter that must be given


class Parameter:
    """One parameter of a pattern type.

    name     the keyword of the API class (``spacing``)
    kind     "length" (mm), "ratio", "fraction", "number", "count", "bool" or "choice"
    default  its value when not given (``REQUIRED``: it must be given; None: off)
    prop     the NodePattern document property that holds it (None: not in the object)
    help     one line for the property editor and the CLI's help
    unit     "mm" for lengths
    key      its key in the JSON form when not *name* (a Region's transition is "extent")
    stored   whether the JSON form holds it (a Hole's depth goes into its anchor instead)
    zero_is_none  the document property's 0 means None (an outer spacing of 0: the base)
    choices  the values of a "choice"
    on       the placements where the document property applies (a Hole's depth: on a rim
             edge only); elsewhere the keyword is None
    prop_default  the document property's initial value (default: *default*)
    """

    def __init__(self, name, kind, default, prop, help, unit="", key=None, stored=True,
                 zero_is_none=False, choices=(), on=None, prop_default=None):
        self.name, self.kind, self.default, self.prop, self.help, self.unit = (
            name, kind, default, prop, help, unit)
        self.key = key or name
        self.stored = stored
        self.zero_is_none = zero_is_none
        self.choices = tuple(choices)
        self.on = on
        self.prop_default = default if prop_default is None else prop_default

    @property
    def property_type(self):
        return {"length": "App::PropertyLength", "bool": "App::PropertyBool",
                "count": "App::PropertyInteger", "choice": "App::PropertyEnumeration"
                }.get(self.kind, "App::PropertyFloat")

    def from_property(self, value):
        """The keyword value of a document property's value."""
        if self.kind == "length":
            value = float(value.getValueAs("mm")) if hasattr(value, "getValueAs") else float(value)
        elif self.kind == "bool":
            value = bool(value)
        elif self.kind == "count":
            value = int(value)
        elif self.kind in ("ratio", "fraction", "number"):
            value = float(value)
        if self.zero_is_none and not value:
            return None
        return value

    def to_property(self, value):
        """The document property's value of a keyword value (None: 0 where 0 means None)."""
        if value is None and self.zero_is_none:
            return 0.0
        return value

    def __repr__(self):
        return "Parameter(%r, %r)" % (self.name, self.kind)


# a document property of a NodePattern object that no parameter holds; mode is FreeCAD's
# editor mode (0 editable, 1 read-only, 2 hidden)
Property = collections.namedtuple("Property", "type name help default mode")


class PatternType:
    """The declaration of one pattern type (see the module docstring)."""

    def __init__(self, name, cls, placed_on, parameters, icon=None, pick="", fits=None,
                 make=None, help="", source="", default_source=None, properties=(),
                 save=None, load=None, describe=None, keys=()):
        self.name = name
        self.cls = cls
        self.placed_on = tuple(placed_on)
        self.parameters = tuple(parameters)
        self.icon = icon or "FuzzyMesh_Pattern" + name
        self.pick = pick
        self._fits = fits
        self._make = make
        self.help = help or (cls.__doc__ or "").strip().split("\n")[0]
        self.source = source
        self.default_source = default_source
        self.extra_properties = tuple(properties)
        self.save = save
        self.load = load
        self.describe = describe
        self.keys = tuple(keys)

    @property
    def anchored(self):
        """Whether it is placed on picked geometry (a NodePattern object with a Reference)."""
        return any(p in ("vertex", "edge", "face", "point", "box") for p in self.placed_on)

    @property
    def is_object(self):
        """Whether a NodePattern document object describes it (the base and the geometry's
        pattern are properties of the mesh object instead)."""
        return not set(self.placed_on) & {"domain", "shape"}

    def parameter(self, name):
        for p in self.parameters:
            if p.name == name:
                return p
        return None

    @property
    def properties(self):
        """The document properties its parameters use."""
        return [p.prop for p in self.parameters if p.prop]

    def fits(self, element):
        return bool(self._fits(element)) if self._fits is not None else False

    def make(self, anchor, values):
        """A pattern from its anchor and keyword values."""
        if self._make is not None:
            return self._make(anchor, values)
        return self.cls(anchor, **values) if self.anchored else self.cls(**values)

    def values_of_dict(self, d):
        """Keyword values from a JSON form (its stored parameters; absent ones take their
        defaults; a required one that is absent raises KeyError)."""
        out = {}
        for p in self.parameters:
            if not p.stored:
                continue
            if p.key in d:
                out[p.name] = d[p.key]
            elif p.default is REQUIRED:
                raise KeyError(p.key)
            else:
                out[p.name] = p.default
        return out

    def __repr__(self):
        return "PatternType(%r)" % self.name


class Pattern:
    """Base class of the node patterns: ``to_core()`` (numeric pattern), ``to_dict()``."""

    kind = None

    def to_core(self):
        raise NotImplementedError

    def to_dict(self):
        raise NotImplementedError

    def bind(self, shape):
        """This pattern completed from the shape being meshed (the same pattern by default;
        a Hole picked by a rim edge takes the whole hole wall)."""
        return self

    @classmethod
    def from_dict(cls, d):
        return pattern_from_dict(d)


_TYPES = {}
_loaded = [False]


def declare(pattern_type):
    """Register *pattern_type*; returns it (a module declares ``TYPE = declare(...)``)."""
    _TYPES[pattern_type.name] = pattern_type
    return pattern_type


def _load():
    if not _loaded[0]:
        _loaded[0] = True
        for m in MODULES:
            importlib.import_module("." + m, __package__)


def types():
    """Every declared type, in declaration order."""
    _load()
    return list(_TYPES.values())


def get(name):
    """The declaration of the type *name*, or None."""
    _load()
    return _TYPES.get(name)


def names(objects=False):
    """The names of the declared types (``objects``: only those a NodePattern describes)."""
    return [t.name for t in types() if t.is_object or not objects]


def pattern_from_dict(d):
    """The pattern ``to_dict()`` wrote (plain JSON-able data), read by its type's
    declaration (``registry``)."""
    t = d.get("type") if isinstance(d, dict) else None
    decl = get(t) if isinstance(t, str) else None
    if decl is None:
        raise InputError("not a pattern description: %r; expected a dict with 'type' one of %s"
                         % (d if not isinstance(d, dict) else d.get("type"),
                            ", ".join(names())))
    if hasattr(decl.cls, "from_dict") and "from_dict" in vars(decl.cls):
        return decl.cls.from_dict(d)
    try:
        anchor = _core.anchor_from_dict(d["anchor"]) if decl.anchored else None
        values = decl.values_of_dict(d)
        if decl.anchored:
            values["ref"] = d.get("ref")
        p = decl.make(anchor, values)
    except KeyError as e:
        raise InputError("%s pattern description lacks %s" % (t, e)) from None
    if decl.anchored:
        p.ref_object = d.get("ref_object")
    return p
