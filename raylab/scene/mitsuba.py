"""Mitsuba 3 XML scenes, loaded with Mitsuba's conventions (``shared/refs/README.md``).

``load_mitsuba(path, **overrides)`` returns a :class:`~raylab.scene.builder.FrozenScene`;
``parse_mitsuba`` stops before freezing and returns the :class:`~raylab.scene.builder.Scene`.

What is read (Mitsuba 3 plugin names and defaults):

* ``<sensor type="perspective">``: ``fov`` / ``focal_length``, ``fov_axis`` (x, y, diagonal,
  smaller, larger), ``near_clip``, ``far_clip``, ``to_world``; ``thinlens`` is rendered as a
  pinhole (warning). ``<film type="hdrfilm">``: ``width``, ``height`` (768×576), the
  reconstruction filter (raylab always uses the box filter: another one, including hdrfilm's
  default Gaussian, gets a warning). ``<sampler>``: ``sample_count`` (4), ``seed``, the type.
* ``<integrator>``: ``max_depth`` (−1), ``rr_depth`` (5); the type is kept in
  ``settings["mitsuba_integrator"]``.
* shapes ``obj``, ``ply``, ``rectangle``, ``cube``, ``disk``, ``sphere`` with ``to_world``,
  ``flip_normals``, ``face_normals``, ``flip_tex_coords``, a nested or referenced BSDF (default
  ``diffuse`` 0.5) and area emitter.
* BSDFs ``diffuse``, ``conductor`` and ``roughconductor`` (``material="none"``), ``dielectric``,
  ``thindielectric``, ``plastic``, ``twosided``; emitters ``area``, ``point``, ``spot``,
  ``directional``, ``constant``.
* values ``float``, ``integer``, ``boolean``, ``string``, ``point``, ``vector``, ``rgb``,
  ``spectrum`` (a constant, ``wavelength:value`` pairs or a ``.spd`` file, converted exactly as
  Mitsuba's RGB variants do, :mod:`raylab.scene.spectrum`), ``transform`` (``translate``,
  ``rotate``, ``scale``, ``matrix``, ``lookat``, :mod:`raylab.scene.transform`).
* ``<ref>`` / ``id`` (objects declared once, anywhere, used by reference, including area emitters
  declared at the top level), ``<alias>``, ``<default>`` with ``$name`` substitution and
  overrides (``load_mitsuba(path, spp="16")``), ``<include>``, ``<path>`` search folders.
* Mitsuba 0.6 camelCase parameter names (``toWorld``, ``sampleCount``, ``intIOR``) and the
  ``lookAt`` tag are accepted (for any ``version``, Mitsuba itself only upgrades version < 2).

File names resolve, in order: against the ``<path>`` folders (last declared first), the main XML
file's folder, the folder of the file holding the element (an included file), the working
directory.

Everything else is refused with a :class:`~raylab.scene.errors.SceneError` naming the file, the
line and the element: unknown plugins or parameters (Mitsuba refuses unused parameters too),
textures, environment maps, other shapes and BSDFs, media, spectral-only plugins. Where raylab
can render a close substitute it warns instead (:class:`~raylab.scene.errors.SceneWarning`):
box filter instead of another reconstruction filter, GGX instead of Beckmann, pinhole instead
of a thin lens, ignored ``hide_emitters`` / ``sampling_weight``.
"""
import math
import os
import xml.parsers.expat as expat

import numpy as np

from raylab.materials import params as mp
from raylab.scene import transform as T
from raylab.scene.builder import Scene, perspective_camera
from raylab.scene.errors import SceneError, scene_warn
from raylab.scene.mesh import load_mesh
from raylab.scene.spectrum import parse_spectrum_pairs, read_spd, spectrum_to_rgb

__all__ = ["load_mitsuba", "parse_mitsuba", "MITSUBA_DEFAULTS"]

MITSUBA_DEFAULTS = {"width": 768, "height": 576, "spp": 4, "max_depth": -1, "rr_depth": 5}
"""Mitsuba's settings when the file does not say: hdrfilm 768×576, independent sampler 4 spp,
``path`` integrator with unlimited depth and Russian roulette from depth 5."""

MAX_NESTING = 100
"""Deepest element nesting a scene file may have (includes count as one level each): deeper
files (e.g. thousands of nested ``twosided``) are refused with a SceneError instead of
exhausting Python's recursion limit."""

_PROPERTY_TAGS = {"boolean", "integer", "float", "string", "point", "vector", "rgb", "spectrum", "transform"}
_TRANSFORM_OPS = {"translate", "rotate", "scale", "matrix", "lookat", "lookAt"}
_OBJECT_TAGS = {"scene", "sensor", "film", "emitter", "sampler", "shape", "texture", "volume", "medium", "bsdf",
                "integrator", "phase", "rfilter", "spectrum"}

# Mitsuba 3 plugin names, to tell a typo ("unknown plugin") from a real plugin raylab does not render.
_KNOWN = {
    "bsdf": {"blendbsdf", "bumpmap", "conductor", "dielectric", "diffuse", "hair", "mask", "measured",
             "measured_polarized", "normalmap", "null", "plastic", "polarizer", "pplastic", "principled",
             "principledthin", "retarder", "roughconductor", "roughdielectric", "roughplastic", "thindielectric",
             "twosided", "circular"},
    "emitter": {"area", "constant", "directional", "directionalarea", "envmap", "point", "projector", "spot",
                "sunsky"},
    "shape": {"cube", "cylinder", "disk", "obj", "ply", "rectangle", "serialized", "shapegroup", "instance",
              "sphere", "linearcurve", "bsplinecurve", "sdfgrid", "ellipsoids", "ellipsoidsmesh", "merge"},
    "sensor": {"perspective", "thinlens", "orthographic", "radiancemeter", "irradiancemeter", "distant", "batch"},
    "film": {"hdrfilm", "specfilm"},
    "rfilter": {"box", "tent", "gaussian", "mitchell", "catmullrom", "lanczos"},
    "sampler": {"independent", "stratified", "multijitter", "orthogonal", "ldsampler"},
    "integrator": {"path", "direct", "volpath", "volpathmis", "aov", "moment", "ptracer", "depth", "stokes",
                   "prb", "prb_basic", "prbvolpath", "direct_projective", "prb_projective"},
    "texture": {"bitmap", "checkerboard", "mesh_attribute", "volume"},
    "spectrum": {"uniform", "regular", "irregular", "blackbody", "d65", "srgb"},
}
_SUPPORTED = {
    "bsdf": {"diffuse", "conductor", "roughconductor", "dielectric", "thindielectric", "plastic", "twosided"},
    "emitter": {"area", "constant", "directional", "point", "spot"},
    "shape": {"obj", "ply", "rectangle", "cube", "disk", "sphere"},
    "sensor": {"perspective", "thinlens"},
    "film": {"hdrfilm"},
    "rfilter": set(_KNOWN["rfilter"]),
    "sampler": set(_KNOWN["sampler"]),
    "integrator": set(_KNOWN["integrator"]),
}
_SAMPLER_MAP = {"independent": "independent", "stratified": "stratified", "multijitter": "stratified",
                "orthogonal": "stratified", "ldsampler": "sobol"}


# ---------------------------------------------------------------------------------------------
# XML with line numbers
# ---------------------------------------------------------------------------------------------

class _Node:
    __slots__ = ("tag", "attrs", "children", "line", "file")

    def __init__(self, tag, attrs, line, file):
        self.tag = tag
        self.attrs = attrs
        self.children = []
        self.line = line
        self.file = file

    def describe(self):
        shown = " ".join(f'{k}="{self.attrs[k]}"' for k in ("type", "name", "id") if k in self.attrs)
        return f"<{self.tag}{' ' + shown if shown else ''}>"

    @property
    def where(self):
        return (self.file, self.line, self.describe())


def _parse_file(path, where=None):
    """Parse an XML file into :class:`_Node` s carrying their line numbers (expat)."""
    try:
        with open(path, "rb") as fh:
            data = fh.read()
    except FileNotFoundError:
        if where:
            raise SceneError(f"included file {path!r} not found", *where) from None
        raise SceneError("scene file not found", path) from None
    except IsADirectoryError:
        raise SceneError("expected an XML scene file, got a directory", path) from None
    except OSError as e:
        raise SceneError(f"cannot read scene file: {e.strerror}", path) from None
    parser = expat.ParserCreate()
    parser.buffer_text = True
    stack, root = [], []

    def start(tag, attrs):
        node = _Node(tag, dict(attrs), parser.CurrentLineNumber, path)
        if stack:
            stack[-1].children.append(node)
        else:
            root.append(node)
        stack.append(node)

    def end(tag):
        stack.pop()

    def text(data):
        if data.strip():
            raise SceneError(f"unexpected text content {data.strip()[:40]!r}", path, parser.CurrentLineNumber,
                             stack[-1].describe() if stack else None)

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.CharacterDataHandler = text
    try:
        parser.Parse(data, True)
    except expat.ExpatError as e:
        raise SceneError(f"malformed XML: {expat.ErrorString(e.code)} (column {e.offset + 1})", path,
                         e.lineno) from None
    return root[0]


def _snake(name):
    """Mitsuba's camelCase → snake_case upgrade of parameter names (``intIOR`` → ``int_ior``)."""
    s = name
    i = 0
    while i < len(s) - 1:
        if s[i].islower() and s[i + 1].isupper():
            s = s[:i + 1] + "_" + s[i + 1:]
            i += 2
            while i < len(s) and s[i].isupper():
                s = s[:i] + s[i].lower() + s[i + 1:]
                i += 1
        else:
            i += 1
    return s


def _version(text, node):
    try:
        parts = tuple(int(p) for p in str(text).split("."))
    except ValueError:
        raise SceneError(f"could not parse version number {text!r}", *node.where) from None
    return parts + (0,) * (3 - len(parts))


# ---------------------------------------------------------------------------------------------
# property access with "every parameter must be used" checking
# ---------------------------------------------------------------------------------------------

class _Prop:
    __slots__ = ("kind", "value", "node")

    def __init__(self, kind, value, node):
        self.kind = kind
        self.value = value
        self.node = node


class _Props:
    """The parameters and nested objects of one object element; :meth:`finish` refuses leftovers."""

    def __init__(self, loader, node):
        self.loader = loader
        self.node = node
        self.props = {}
        self.objects = []          # (name or None, target node, referencing node)
        self.used = set()
        within_emitter = node.tag == "emitter"
        for ch in node.children:
            tag = ch.tag
            if tag in _PROPERTY_TAGS and "type" not in ch.attrs:
                if "name" not in ch.attrs:
                    raise SceneError(f"missing attribute 'name' in <{tag}>", *ch.where)
                name = ch.attrs["name"]
                if name in self.props:
                    prev = self.props[name].node
                    raise SceneError(f"duplicate parameter {name!r} (previous at line {prev.line})", *ch.where)
                self.props[name] = _Prop(tag, loader._value(ch, within_emitter), ch)
            elif tag == "ref":
                target = loader._lookup(ch)
                self.objects.append((ch.attrs.get("name"), target, ch))
            elif tag in _OBJECT_TAGS or "type" in ch.attrs:
                self.objects.append((ch.attrs.get("name"), ch, ch))
            else:
                raise SceneError(f"unexpected element <{tag}> inside {node.describe()}", *ch.where)

    # -- typed getters --
    def _get(self, name, kinds, default, what):
        p = self.props.get(name)
        if p is None:
            for oname, target, ref in self.objects:
                if oname == name:
                    raise SceneError(f"parameter {name!r} given as a {target.describe()} object: {what} expected "
                                     f"(raylab does not render textures or spectrum plugins)", *ref.where)
            return default
        self.used.add(name)
        if p.kind not in kinds:
            raise SceneError(f"parameter {name!r} must be {what}, got <{p.kind}>", *p.node.where)
        return p.value

    def has(self, name):
        return name in self.props or any(o[0] == name for o in self.objects)

    def float(self, name, default=None):
        v = self._get(name, ("float", "integer"), default, "a <float>")
        return None if v is None else float(v)

    def int(self, name, default=None):
        p = self.props.get(name)
        if p is not None and p.kind == "float" and float(p.value).is_integer():
            self.used.add(name)
            return int(p.value)
        return self._get(name, ("integer",), default, "an <integer>")

    def bool(self, name, default=False):
        return self._get(name, ("boolean",), default, "a <boolean>")

    def string(self, name, default=None):
        return self._get(name, ("string",), default, "a <string>")

    def point(self, name, default=None):
        v = self._get(name, ("point", "vector"), default, "a <point>")
        return None if v is None else np.asarray(v, dtype=np.float64)

    def vector(self, name, default=None):
        v = self._get(name, ("vector", "point"), default, "a <vector>")
        return None if v is None else np.asarray(v, dtype=np.float64)

    def color(self, name, default):
        v = self._get(name, ("rgb", "spectrum", "float", "integer"), None, "an <rgb>, <spectrum> or <float>")
        if v is None:
            return np.full(3, float(default)) if np.isscalar(default) else np.asarray(default, dtype=np.float64)
        return np.full(3, float(v)) if np.isscalar(v) else np.asarray(v, dtype=np.float64)

    def ior(self, name, default):
        v = self._get(name, ("float", "integer", "string"), default, "a <float> or a <string> material name")
        if isinstance(v, str):
            try:
                return float(v)
            except ValueError:
                return v
        return float(v)

    def transform(self, name="to_world"):
        return self._get(name, ("transform",), None, "a <transform>")

    def ignore(self, *names, warn=None):
        for n in names:
            if n in self.props:
                self.used.add(n)
                if warn:
                    scene_warn(warn.format(name=n), *self.props[n].node.where)

    def where_of(self, name):
        return self.props[name].node.where if name in self.props else self.node.where

    def take(self, tag):
        """Nested objects of element ``tag`` (as ``(name, node, referencing node)``), marked used."""
        out = [o for o in self.objects if o[1].tag == tag]
        self.objects = [o for o in self.objects if o[1].tag != tag]
        return out

    def finish(self, expected):
        left = [n for n in self.props if n not in self.used]
        if left:
            node = self.props[left[0]].node
            exp = ", ".join(sorted(expected)) if expected else "none"
            raise SceneError(f"unknown parameter{'s' if len(left) > 1 else ''} {', '.join(repr(n) for n in left)} "
                             f"of {self.node.describe()} (line {self.node.line}); expected: {exp}", *node.where)
        if self.objects:
            _, target, ref = self.objects[0]
            raise SceneError(f"unexpected {target.describe()} inside {self.node.describe()}", *ref.where)


# ---------------------------------------------------------------------------------------------
# the loader
# ---------------------------------------------------------------------------------------------

class _Loader:
    def __init__(self, path, overrides):
        self.path = os.path.abspath(os.fspath(path))
        self.shown = os.fspath(path)
        self.params = {}      # name -> [value, used]
        for k, v in overrides.items():
            if isinstance(v, bool):
                v = "true" if v else "false"
            self.params[str(k)] = [str(v), False]
        self.search = []
        self.ids = {}
        self.aliases = {}
        self.attached = set()
        self.bsdf_cache = {}
        self.bsdf_active = set()
        self.include_stack = [os.path.realpath(self.path)]
        self.top = []

    # -- pass 1: read files, substitute $params, expand include/default/path/alias, collect ids --
    def _subst(self, node):
        for k, v in node.attrs.items():
            if "$" not in v:
                continue
            for name in sorted(self.params, key=len, reverse=True):
                token = "$" + name
                if token in v:
                    v = v.replace(token, self.params[name][0])
                    self.params[name][1] = True
            if "$" in v:
                raise SceneError(f"undefined parameter(s) in {k}={v!r} (declare them with <default> or pass "
                                 "them as overrides)", *node.where)
            node.attrs[k] = v

    def _upgrade(self, node, version):
        """Names: camelCase → snake_case; the 0.6 ``lookAt`` tag; 0.6 diffuse's diffuse_reflectance."""
        if node.tag == "lookAt":
            node.tag = "lookat"
        if "name" in node.attrs and node.tag != "default":
            node.attrs["name"] = _snake(node.attrs["name"])
        if version < (2, 0, 0) and node.tag == "bsdf" and node.attrs.get("type") == "diffuse":
            for ch in node.children:
                if _snake(ch.attrs.get("name", "")) == "diffuse_reflectance":
                    ch.attrs["name"] = "reflectance"

    def _register(self, node):
        if "id" in node.attrs and (node.tag in _OBJECT_TAGS or "type" in node.attrs):
            i = node.attrs["id"]
            if i in self.ids or i in self.aliases:
                prev = self.ids.get(i) or self.aliases[i][1]
                raise SceneError(f"duplicate id {i!r} (previous at {prev.file}:{prev.line})", *node.where)
            self.ids[i] = node

    def _expand(self, children, depth, version):
        """Process children in document order: returns the resulting node list."""
        out = []
        if depth + len(self.include_stack) - 1 > MAX_NESTING and children:
            ch = children[0]
            raise SceneError(f"elements nested deeper than {MAX_NESTING} levels; expected a flatter scene "
                             "(a recursion bomb?)", *ch.where)
        for ch in children:
            self._subst(ch)
            self._upgrade(ch, version)
            tag = ch.tag
            if tag == "default":
                if "name" not in ch.attrs or "value" not in ch.attrs:
                    raise SceneError("<default> needs 'name' and 'value' attributes", *ch.where)
                name = ch.attrs["name"]
                if not name or "," in name:
                    raise SceneError(f"invalid parameter name {name!r} in <default>", *ch.where)
                if name not in self.params:
                    self.params[name] = [ch.attrs["value"], True]
                continue
            if tag == "path":
                if depth != 1:
                    raise SceneError("<path> can only be a child of the root <scene>", *ch.where)
                if "value" not in ch.attrs:
                    raise SceneError("<path> needs a 'value' attribute", *ch.where)
                folder = ch.attrs["value"]
                if not os.path.isabs(folder):
                    cand = os.path.join(os.path.dirname(ch.file), folder)
                    folder = cand if os.path.isdir(cand) else os.path.abspath(folder)
                if not os.path.isdir(folder):
                    raise SceneError(f"<path>: folder {ch.attrs['value']!r} not found", *ch.where)
                self.search.insert(0, folder)
                continue
            if tag == "alias":
                if "id" not in ch.attrs or "as" not in ch.attrs:
                    raise SceneError("<alias> needs 'id' and 'as' attributes", *ch.where)
                src, dst = ch.attrs["id"], ch.attrs["as"]
                if dst in self.ids or dst in self.aliases:
                    raise SceneError(f"duplicate id {dst!r}", *ch.where)
                if src not in self.ids and src not in self.aliases:
                    raise SceneError(f"<alias>: referenced id {src!r} not found", *ch.where)
                self.aliases[dst] = (src, ch)
                continue
            if tag == "include":
                if "filename" not in ch.attrs:
                    raise SceneError("<include> needs a 'filename' attribute", *ch.where)
                fname = self._resolve(ch.attrs["filename"], ch, what="included file")
                real = os.path.realpath(fname)
                if real in self.include_stack:
                    loop = self.include_stack[self.include_stack.index(real):]
                    chain = " -> ".join(os.path.basename(f) for f in loop)
                    raise SceneError(f"include cycle: {chain} -> {os.path.basename(real)}; expected each file "
                                     "to be included at most once along a chain", *ch.where)
                sub = _parse_file(fname, ch.where)
                sub_version = version
                if "version" in sub.attrs:
                    sub_version = _version(sub.attrs["version"], sub)
                self.include_stack.append(real)
                try:
                    if sub.tag == "scene":
                        out.extend(self._expand(sub.children, depth, sub_version))
                    else:
                        out.extend(self._expand([sub], depth, sub_version))
                finally:
                    self.include_stack.pop()
                continue
            self._register(ch)
            ch.children = self._expand(ch.children, depth + 1, version)
            out.append(ch)
        return out

    def _resolve(self, fname, node, what="file"):
        fname = os.path.expanduser(fname)
        if os.path.isabs(fname):
            if os.path.exists(fname):
                return fname
            raise SceneError(f"{what} {fname!r} not found", *node.where)
        folders = list(self.search) + [os.path.dirname(self.path)]
        own = os.path.dirname(os.path.abspath(node.file))
        if own not in folders:
            folders.append(own)
        folders.append(os.getcwd())
        for d in folders:
            cand = os.path.join(d, fname)
            if os.path.exists(cand):
                return cand
        raise SceneError(f"{what} {fname!r} not found (looked in: {', '.join(dict.fromkeys(folders))})", *node.where)

    def _lookup(self, ref):
        if "id" not in ref.attrs:
            raise SceneError("<ref> needs an 'id' attribute", *ref.where)
        i = ref.attrs["id"]
        seen = set()
        while i in self.aliases:
            if i in seen:
                raise SceneError(f"alias cycle through {i!r}", *ref.where)
            seen.add(i)
            i = self.aliases[i][0]
        if i not in self.ids:
            raise SceneError(f"reference to unknown id {ref.attrs['id']!r}", *ref.where)
        return self.ids[i]

    # -- values --
    def _value(self, node, within_emitter):
        tag, a = node.tag, node.attrs
        name = a.get("name", "")

        def need(*keys, optional=()):
            extra = set(a) - set(keys) - set(optional) - {"name"}
            if extra:
                raise SceneError(f"unexpected attribute(s) {', '.join(sorted(extra))} in <{tag}>", *node.where)
            for k in keys:
                if k not in a:
                    raise SceneError(f"missing attribute {k!r} in <{tag}>", *node.where)

        try:
            if tag == "boolean":
                need("value")
                v = a["value"].strip().lower()
                if v not in ("true", "false"):
                    raise ValueError(f"could not parse boolean value {a['value']!r} -- must be 'true' or 'false'")
                return v == "true"
            if tag == "integer":
                need("value")
                try:
                    return int(a["value"].strip())
                except ValueError:
                    raise ValueError(f"could not parse integer value {a['value']!r}") from None
            if tag == "float":
                need("value")
                try:
                    v = float(a["value"].strip())
                except ValueError:
                    raise ValueError(f"could not parse floating point value {a['value']!r}") from None
                if not math.isfinite(v):
                    raise ValueError(f"expected a finite number, got {a['value']!r} (NaN and Inf are not allowed)")
                return v
            if tag == "string":
                need("value")
                return a["value"]
            if tag in ("point", "vector"):
                need(optional=("value", "x", "y", "z"))
                return T._xyz(a, 0.0, tag)
            if tag == "rgb":
                need("value")
                v = T.parse_floats(a["value"], "value")
                if len(v) == 1:
                    v = v * 3
                if len(v) != 3:
                    raise ValueError(f"<rgb> requires one or three values, got {a['value']!r}")
                return np.array(v, dtype=np.float64)
            if tag == "spectrum":
                need(optional=("value", "filename"))
                if ("value" in a) == ("filename" in a):
                    raise ValueError("<spectrum> requires one of the 'value' or 'filename' attributes")
                if "filename" in a:
                    wl, val = read_spd(self._resolve(a["filename"], node, what="spectrum file"))
                    return spectrum_to_rgb(wavelengths=wl, values=val, within_emitter=within_emitter, name=name,
                                           context=node.where)
                toks = [t for t in a["value"].replace(",", " ").split() if t]
                if len(toks) == 1 and ":" not in toks[0]:
                    return spectrum_to_rgb(T.parse_floats(toks[0], "value")[0], within_emitter=within_emitter,
                                           name=name)
                wl, val = parse_spectrum_pairs(a["value"])
                return spectrum_to_rgb(wavelengths=wl, values=val, within_emitter=within_emitter, name=name,
                                       context=node.where)
            if tag == "transform":
                need()
                ops = []
                for ch in node.children:
                    if ch.tag not in _TRANSFORM_OPS:
                        raise SceneError(f"<transform> can only contain transform operations "
                                         f"(translate, rotate, scale, matrix, lookat), got <{ch.tag}>", *ch.where)
                    try:
                        ops.append(T.op_matrix(ch.tag, ch.attrs))
                    except ValueError as e:
                        raise SceneError(str(e), *ch.where) from None
                    if ch.tag == "rotate":
                        axis = np.asarray(T._xyz({k: v for k, v in ch.attrs.items() if k != "angle"}, 0.0, "rotate"))
                        if abs(np.linalg.norm(axis) - 1.0) > 1e-6:
                            scene_warn(f"rotation axis {axis.tolist()} is not a unit vector: like Mitsuba, raylab "
                                       "does not normalise it, so this rotation also scales (positions match "
                                       "Mitsuba; shading normals use the exact inverse transpose, which Mitsuba "
                                       "does not for such a rotation)", *ch.where)
                m = np.eye(4)
                for op, ch in zip(ops, node.children):
                    try:
                        m = T.premultiply(op, m)
                    except ValueError as e:
                        raise SceneError(str(e), *ch.where) from None
                return m
        except ValueError as e:
            raise SceneError(str(e), *node.where) from None
        raise SceneError(f"unexpected element <{tag}>", *node.where)

    # -- plugin checks --
    def _check_type(self, node, category):
        t = node.attrs.get("type")
        if t is None:
            raise SceneError(f"missing attribute 'type' in <{node.tag}>", *node.where)
        if t not in _KNOWN.get(category, ()):
            raise SceneError(f"unknown {category} plugin {t!r} (raylab reads: "
                             f"{', '.join(sorted(_SUPPORTED.get(category, ())))})", *node.where)
        if t not in _SUPPORTED.get(category, ()):
            raise SceneError(f"the Mitsuba {category} plugin {t!r} is not supported by raylab (it renders: "
                             f"{', '.join(sorted(_SUPPORTED.get(category, ())))})", *node.where)
        return t

    # -- pass 2: instantiate --
    def load(self):
        root = _parse_file(self.path)
        if root.tag != "scene":
            raise SceneError(f"root element must be <scene>, got <{root.tag}>", *root.where)
        if "version" not in root.attrs:
            raise SceneError("missing version attribute in root element <scene> (e.g. version=\"3.0.0\")",
                             *root.where)
        version = _version(root.attrs["version"], root)
        extra = set(root.attrs) - {"version"}
        if extra:
            raise SceneError(f"unexpected attribute(s) {', '.join(sorted(extra))} in <scene>", *root.where)
        children = self._expand(root.children, 1, version)
        unused = [k for k, (v, used) in self.params.items() if not used]
        if unused:
            raise SceneError(f"unused override(s) {', '.join(repr(u) for u in unused)}: the file has no "
                             f"{', '.join('$' + u for u in unused)} (declare them with <default>)", self.shown)
        name = os.path.splitext(os.path.basename(self.path))[0]
        scene = Scene(name=name, source=self.shown, **MITSUBA_DEFAULTS)
        scene.settings["mitsuba_integrator"] = "path"
        scene.settings["sampler"] = "independent"
        scene.settings["seed"] = 0
        self.scene = scene
        sensors, integrators, env = [], [], []
        for ch in children:
            node = self._lookup(ch) if ch.tag == "ref" else ch
            tag = node.tag
            if tag in _PROPERTY_TAGS and "type" not in node.attrs:
                raise SceneError(f"unknown scene parameter {node.attrs.get('name')!r}", *node.where)
            if tag == "sensor":
                sensors.append(node)
            elif tag == "integrator":
                integrators.append(node)
            elif tag == "shape":
                self._shape(node)
            elif tag == "emitter":
                t = self._check_type(node, "emitter")
                if t == "area":
                    continue          # only through a <ref> from a shape (checked below)
                if t == "constant":
                    env.append(node)
                self._emitter(node, t)
            elif tag in ("bsdf", "texture", "rfilter", "film", "sampler", "spectrum"):
                if "id" not in node.attrs and tag in ("bsdf", "texture"):
                    scene_warn(f"top-level {node.describe()} without an id is never used", *node.where)
                elif tag in ("rfilter", "film", "sampler"):
                    scene_warn(f"top-level {node.describe()} is ignored (it belongs inside a <sensor>)", *node.where)
            elif tag in ("medium", "phase", "volume"):
                raise SceneError(f"participating media are not supported by raylab ({node.describe()})", *node.where)
            else:
                raise SceneError(f"unexpected element {node.describe()} in <scene>", *node.where)
        if len(env) > 1:
            raise SceneError("only one environment emitter can be specified per scene "
                             f"(first at line {env[0].line})", *env[1].where)
        if integrators:
            if len(integrators) > 1:
                scene_warn("more than one <integrator>: raylab reads the first", *integrators[1].where)
            self._integrator(integrators[0])
        if sensors:
            if len(sensors) > 1:
                scene_warn("more than one <sensor>: raylab renders the first", *sensors[1].where)
            self._sensor(sensors[0])
        for i, node in self.ids.items():
            if node.tag == "emitter" and node.attrs.get("type") == "area" and id(node) not in self.attached:
                raise SceneError(f"area emitter {i!r} is not attached to any shape (reference it from a <shape>)",
                                 *node.where)
        return scene

    # -- integrator, sensor, film, sampler --
    def _integrator(self, node):
        t = self._check_type(node, "integrator")
        P = _Props(self, node)
        s = self.scene.settings
        s["mitsuba_integrator"] = t
        if t in ("path", "volpath", "volpathmis", "prb", "prb_basic", "prbvolpath", "ptracer"):
            s["max_depth"] = P.int("max_depth", -1)
            s["rr_depth"] = P.int("rr_depth", 5)
            if P.bool("hide_emitters", False):
                scene_warn("hide_emitters is not supported: directly visible emitters are rendered",
                           *P.where_of("hide_emitters"))
            if t == "ptracer":
                P.ignore("samples_per_pass")
            P.finish({"max_depth", "rr_depth", "hide_emitters"})
        elif t == "direct":
            s["max_depth"] = 2
            if P.bool("hide_emitters", False):
                scene_warn("hide_emitters is not supported: directly visible emitters are rendered",
                           *P.where_of("hide_emitters"))
            P.ignore("shading_samples", "emitter_samples", "bsdf_samples")
            scene_warn("integrator 'direct': raylab renders direct illumination as max_depth=2 "
                       "(emitter/bsdf sample counts are not used)", *node.where)
            P.finish({"shading_samples", "emitter_samples", "bsdf_samples", "hide_emitters"})
        else:
            s["max_depth"] = P.int("max_depth", -1)
            s["rr_depth"] = P.int("rr_depth", 5)
            scene_warn(f"integrator {t!r} has no raylab counterpart: only max_depth/rr_depth are kept",
                       *node.where)
            P.used.update(P.props)
            P.objects = []
        if s["max_depth"] == 0 or s["max_depth"] < -1:
            raise SceneError(f"max_depth must be -1 or >= 1, got {s['max_depth']}", *P.where_of("max_depth"))
        if s["rr_depth"] < 1:
            raise SceneError(f"rr_depth must be >= 1, got {s['rr_depth']}", *P.where_of("rr_depth"))

    def _sensor(self, node):
        t = self._check_type(node, "sensor")
        P = _Props(self, node)
        s = self.scene.settings
        width, height = s["width"], s["height"]
        films = P.take("film")
        if len(films) > 1:
            raise SceneError("a sensor can have only one <film>", *films[1][2].where)
        rfilter = "gaussian"
        if films:
            width, height, rfilter = self._film(films[0][1])
        else:
            scene_warn("sensor without <film>: Mitsuba's default hdrfilm is 768x576 with a Gaussian filter; "
                       "raylab uses the box filter", *node.where)
        samplers = P.take("sampler")
        if len(samplers) > 1:
            raise SceneError("a sensor can have only one <sampler>", *samplers[1][2].where)
        if samplers:
            self._sampler(samplers[0][1])
        m = P.transform("to_world")
        m = np.eye(4) if m is None else m
        if P.has("fov") and P.has("focal_length"):
            raise SceneError("specify either a focal length ('focal_length') or a field of view ('fov')", *node.where)
        fov_axis = P.string("fov_axis", "x").lower()
        if P.has("fov"):
            fov = P.float("fov")
        else:
            f = str(P._get("focal_length", ("string", "float"), "50mm", "a <string> like '50mm'")).strip()
            f = f[:-2] if f.endswith("mm") else f
            try:
                fv = float(f)
            except ValueError:
                raise SceneError(f"could not parse the focal length {f!r} (expected '<x>mm')",
                                 *P.where_of("focal_length")) from None
            fov = 2.0 * math.degrees(math.atan(math.sqrt(36.0 * 36.0 + 24.0 * 24.0) / (2.0 * fv)))
            fov_axis = "diagonal"
        near = P.float("near_clip", 0.01)
        far = P.float("far_clip", 1e4)
        for k in ("principal_point_offset_x", "principal_point_offset_y"):
            if P.float(k, 0.0) != 0.0:
                raise SceneError(f"{k} is not supported by raylab's camera (the image would be shifted)",
                                 *P.where_of(k))
        if P.has("srf"):
            raise SceneError("sensor spectral response functions (srf) need a spectral renderer", *P.where_of("srf"))
        P.ignore("shutter_open", "shutter_close", "focus_distance")
        if t == "thinlens":
            scene_warn("thinlens: raylab renders it as a pinhole camera (no depth of field)", *node.where)
            P.ignore("aperture_radius", "focus_distance")
        expected = {"to_world", "fov", "focal_length", "fov_axis", "near_clip", "far_clip", "principal_point_offset_x",
                    "principal_point_offset_y", "shutter_open", "shutter_close", "focus_distance"}
        if t == "thinlens":
            expected |= {"aperture_radius"}
        P.finish(expected)
        if near <= 0 or near >= far:
            raise SceneError(f"need 0 < near_clip < far_clip, got near_clip={near}, far_clip={far}", *node.where)
        cam = perspective_camera(m, fov, width, height, fov_axis, near, far, where=node.where)
        self.scene.set_camera(cam)
        s["rfilter"] = rfilter

    def _film(self, node):
        self._check_type(node, "film")
        P = _Props(self, node)
        w = P.int("width", 768)
        h = P.int("height", 576)
        if w < 1 or h < 1:
            raise SceneError(f"film size must be positive, got {w}x{h}", *node.where)
        cx, cy = P.int("crop_offset_x", 0), P.int("crop_offset_y", 0)
        cw, ch = P.int("crop_width", w), P.int("crop_height", h)
        if (cx, cy, cw, ch) != (0, 0, w, h):
            raise SceneError("crop windows are not supported by raylab (crop_offset/crop_width/crop_height)",
                             *node.where)
        pf = P.string("pixel_format", "rgb").lower()
        if pf not in ("rgb", "rgba"):
            scene_warn(f"pixel_format {pf!r}: raylab renders linear RGB", *P.where_of("pixel_format"))
        P.ignore("file_format", "component_format", "sample_border", "compensate", "banner")
        filters = P.take("rfilter")
        rf = "gaussian"
        if len(filters) > 1:
            raise SceneError("a film can have only one <rfilter>", *filters[1][2].where)
        if filters:
            fnode = filters[0][1]
            rf = self._check_type(fnode, "rfilter")
            FP = _Props(self, fnode)
            FP.used.update(FP.props)     # filter parameters (radius, stddev, B, C, lobes) only matter for non-box
            FP.finish(())
        if rf != "box":
            where = filters[0][1].where if filters else node.where
            scene_warn(f"reconstruction filter {rf!r}{' (hdrfilm default)' if not filters else ''}: raylab uses the "
                       "box filter (a pixel is the plain mean of its samples)", *where)
        P.finish({"width", "height", "crop_offset_x", "crop_offset_y", "crop_width", "crop_height", "pixel_format",
                  "file_format", "component_format", "sample_border", "compensate", "banner"})
        return w, h, rf

    def _sampler(self, node):
        t = self._check_type(node, "sampler")
        P = _Props(self, node)
        s = self.scene.settings
        spp = P.int("sample_count", 4)
        if spp < 1:
            raise SceneError(f"sample_count must be >= 1, got {spp}", *node.where)
        s["spp"] = spp
        s["seed"] = P.int("seed", 0)
        s["sampler"] = _SAMPLER_MAP[t]
        if t in ("multijitter", "orthogonal", "ldsampler"):
            scene_warn(f"sampler {t!r}: raylab uses its {_SAMPLER_MAP[t]!r} sampler", *node.where)
        P.ignore("jitter", "strength", "scramble_seed")
        P.finish({"sample_count", "seed", "jitter", "strength", "scramble_seed"})

    # -- BSDFs --
    def _bsdf(self, node):
        key = id(node)
        if key in self.bsdf_cache:
            return self.bsdf_cache[key]
        if key in self.bsdf_active:
            raise SceneError(f"{node.describe()} refers to itself (directly or through nested BSDFs); expected "
                             "a reference to a BSDF defined elsewhere", *node.where)
        t = self._check_type(node, "bsdf")
        P = _Props(self, node)
        self.bsdf_active.add(key)
        try:
            if t == "twosided":
                inner = P.take("bsdf")
                if not inner or len(inner) > 2:
                    raise SceneError(f"twosided needs one or two nested BSDFs, got {len(inner)}", *node.where)
                specs = [self._bsdf(n) for _, n, _ in inner]
                if len(specs) == 2 and not (specs[0].type == specs[1].type and specs[0].flags == specs[1].flags
                                            and np.array_equal(specs[0].params, specs[1].params)):
                    raise SceneError("twosided with two different BSDFs (front/back) is not supported by raylab",
                                     *node.where)
                spec = mp.twosided(specs[0])
                expected = set()
            elif t == "diffuse":
                spec = mp.diffuse(P.color("reflectance", 0.5))
                expected = {"reflectance"}
            elif t in ("conductor", "roughconductor"):
                material = P.string("material", "none")
                if P.has("eta") or P.has("k") or material.lower() != "none":
                    raise SceneError(f"{t}: complex indices of refraction (material={material!r}, eta, k) are not "
                                     "supported by raylab; use material='none' with specular_reflectance",
                                     *node.where)
                sr = P.color("specular_reflectance", 1.0)
                expected = {"material", "specular_reflectance", "eta", "k"}
                if t == "conductor":
                    spec = mp.conductor(sr)
                else:
                    dist = P.string("distribution", "beckmann").lower()
                    if dist != "ggx":
                        scene_warn(f"roughconductor distribution {dist!r}"
                                   f"{' (Mitsuba default)' if not P.has('distribution') else ''}: raylab renders "
                                   "GGX with the same alpha", *node.where)
                    if P.has("alpha_u") or P.has("alpha_v"):
                        au = P.float("alpha_u", 0.1)
                        av = P.float("alpha_v", au)
                    else:
                        au = av = P.float("alpha", 0.1)
                    spec = mp.roughconductor(au, sr, alpha_v=av, sample_visible=P.bool("sample_visible", True))
                    expected |= {"distribution", "alpha", "alpha_u", "alpha_v", "sample_visible"}
            elif t in ("dielectric", "thindielectric"):
                ctor = mp.dielectric if t == "dielectric" else mp.thindielectric
                spec = ctor(P.ior("int_ior", "bk7"), P.ior("ext_ior", "air"),
                            P.color("specular_reflectance", 1.0), P.color("specular_transmittance", 1.0))
                expected = {"int_ior", "ext_ior", "specular_reflectance", "specular_transmittance"}
            else:   # plastic
                spec = mp.plastic(P.color("diffuse_reflectance", 0.5), P.ior("int_ior", "polypropylene"),
                                  P.ior("ext_ior", "air"), P.bool("nonlinear", False),
                                  P.color("specular_reflectance", 1.0))
                expected = {"diffuse_reflectance", "int_ior", "ext_ior", "nonlinear", "specular_reflectance"}
        except ValueError as e:
            raise SceneError(str(e), *node.where) from None
        finally:
            self.bsdf_active.discard(key)
        P.finish(expected)
        self.bsdf_cache[key] = spec
        return spec

    # -- emitters --
    def _emitter(self, node, t):
        P = _Props(self, node)
        sw = P.float("sampling_weight", 1.0)
        if sw != 1.0:
            scene_warn("sampling_weight is ignored: raylab selects emitters by power", *P.where_of("sampling_weight"))
        s = self.scene
        w = node.where
        m = P.transform("to_world")
        if t == "point":
            pos = P.point("position")
            if pos is not None and m is not None:
                raise SceneError("point: only one of 'position' and 'to_world' can be given", *w)
            if pos is None:
                pos = m[:3, 3] if m is not None else np.zeros(3)
            s.add_point_light(pos, P.color("intensity", 1.0), name=node.attrs.get("id"), where=w)
            P.finish({"position", "to_world", "intensity", "sampling_weight"})
        elif t == "spot":
            if P.has("texture"):
                raise SceneError("spot: projected textures are not supported by raylab", *P.where_of("texture"))
            cut = P.float("cutoff_angle", 20.0)
            beam = P.float("beam_width", None)
            s.add_spot_light(intensity=P.color("intensity", 1.0), cutoff_angle=cut, beam_width=beam,
                             to_world=m if m is not None else np.eye(4), name=node.attrs.get("id"), where=w)
            P.finish({"to_world", "intensity", "cutoff_angle", "beam_width", "sampling_weight"})
        elif t == "directional":
            d = P.vector("direction")
            if d is not None and m is not None:
                raise SceneError("directional: only one of 'direction' and 'to_world' can be given", *w)
            if d is None:
                d = T.apply_vector(m, [0.0, 0.0, 1.0]) if m is not None else np.array([0.0, 0.0, 1.0])
            s.add_directional_light(d, P.color("irradiance", 1.0), name=node.attrs.get("id"), where=w)
            P.finish({"direction", "to_world", "irradiance", "sampling_weight"})
        elif t == "constant":
            s.set_environment(P.color("radiance", 1.0), where=w)
            P.finish({"radiance", "sampling_weight"})
        else:   # area: returns the radiance for the owning shape
            rad = P.color("radiance", 1.0)
            P.finish({"radiance", "sampling_weight"})
            return rad
        return None

    # -- shapes --
    def _shape(self, node):
        t = self._check_type(node, "shape")
        P = _Props(self, node)
        w = node.where
        name = node.attrs.get("id")
        m = P.transform("to_world")
        flip = P.bool("flip_normals", False)
        P.ignore("silhouette_sampling_weight")
        bsdfs = P.take("bsdf")
        if len(bsdfs) > 1:
            raise SceneError("a shape can have only one BSDF", *bsdfs[1][2].where)
        material = self._bsdf(bsdfs[0][1]) if bsdfs else None
        emitters = P.take("emitter")
        if len(emitters) > 1:
            raise SceneError("a shape can have only one emitter", *emitters[1][2].where)
        emission = None
        if emitters:
            enode = emitters[0][1]
            et = self._check_type(enode, "emitter")
            if et != "area":
                raise SceneError(f"only area emitters can be attached to a shape, got {et!r}", *emitters[0][2].where)
            emission = self._emitter(enode, "area")
            self.attached.add(id(enode))
        for tag in ("sensor", "medium", "interior", "exterior"):
            for o in P.objects:
                if o[1].tag == tag:
                    raise SceneError(f"{o[1].describe()} attached to a shape is not supported by raylab", *o[2].where)
        common = {"to_world", "flip_normals", "silhouette_sampling_weight"}
        s = self.scene
        if t in ("obj", "ply"):
            fname = P.string("filename")
            if fname is None:
                raise SceneError(f"{t}: missing the 'filename' parameter", *w)
            face_normals = P.bool("face_normals", False)
            flip_tex = P.bool("flip_tex_coords", t == "obj")
            path = self._resolve(fname, P.props["filename"].node, what="mesh file")
            try:
                mesh = load_mesh(path, flip_tex_coords=flip_tex)
            except SceneError as e:
                raise SceneError(str(e), *w) from None
            if os.path.splitext(path)[1].lower() != "." + t:
                scene_warn(f"{t} shape loads {os.path.basename(path)!r} by its extension", *w)
            P.finish(common | {"filename", "face_normals", "flip_tex_coords"})
            s.add_mesh_data(mesh, material=material, emission=emission, to_world=m, flip_normals=flip,
                            face_normals=face_normals or mesh.face_normals, name=name or mesh.name, where=w)
        elif t == "rectangle":
            P.finish(common)
            s.add_rectangle(m, material, emission, flip, name=name, where=w)
        elif t == "cube":
            P.finish(common)
            s.add_cube(m, material, emission, flip, name=name, where=w)
        elif t == "disk":
            P.finish(common)
            s.add_disk(m, material, emission, flip, name=name, where=w)
        else:   # sphere
            c = P.point("center", np.zeros(3))
            r = P.float("radius", 1.0)
            P.finish(common | {"center", "radius"})
            s.add_sphere(c, r, material, emission, flip, to_world=m, name=name, where=w)


def parse_mitsuba(path, **overrides):
    """Read a Mitsuba 3 XML file into a :class:`~raylab.scene.builder.Scene` (not frozen).

    ``overrides`` set ``$name`` parameters (they win over ``<default>``); an override the file
    does not use is an error, as in Mitsuba.
    """
    return _Loader(path, overrides).load()


def load_mitsuba(path, **overrides):
    """Load a Mitsuba 3 XML scene as a :class:`~raylab.scene.builder.FrozenScene`.

    Parameters
    ----------
    path : str or path-like
        The XML file; relative mesh paths resolve against its folder (and ``<path>`` folders).
    **overrides
        Values for ``$name`` parameters (``load_mitsuba("scene.xml", spp=16)``).

    Returns
    -------
    FrozenScene
        ``settings`` holds the film size, ``spp``, ``max_depth``, ``rr_depth`` (and ``sampler``,
        ``seed``, ``rfilter``, ``mitsuba_integrator``) as the file specifies.

    Raises
    ------
    SceneError
        Missing file, malformed XML, unknown or unsupported plugin or parameter, bad values,
        empty scene, ... (see the module docstring), with file, line and element.
    """
    return parse_mitsuba(path, **overrides).freeze()
