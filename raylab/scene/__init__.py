"""Scenes: the frozen array bundle, the Python builder, Mitsuba 3 XML and mesh loaders, built-ins.

* :class:`Scene` (builder) → :meth:`Scene.freeze` → :class:`FrozenScene` whose ``arrays`` is the
  :class:`~raylab.scene.arrays.SceneArrays` every kernel takes;
* :func:`load` a built-in scene by name (:func:`builtin_names`) or a Mitsuba XML / mesh file;
* :func:`load_mitsuba` (``raylab.scene.mitsuba``), :func:`load_mesh` (``raylab.scene.mesh``);
* :func:`scene_info` / :func:`format_info` (``raylab info``);
* :class:`SceneError` for every bad input, :class:`SceneWarning` where rendering goes on.

The names are imported on first use (PEP 562): every kernel imports the array contract
``raylab.scene.arrays``, which runs this file, and should not pay for the builder, the XML
and mesh loaders or the built-in scenes.
"""
import importlib

_SOURCES = {
    "arrays": ("SceneArrays",),
    "errors": ("SceneError", "SceneWarning"),
    "builder": ("FrozenScene", "Scene", "ShapeRecord", "default_camera", "perspective_camera", "resize_camera"),
    "mesh": ("MeshData", "load_mesh"),
    "mitsuba": ("load_mitsuba", "parse_mitsuba"),
    "builtin": ("builtin_names", "describe_builtin", "load", "load_builtin"),
    "info": ("format_info", "scene_info"),
}
_MODULE_OF = {name: mod for mod, names in _SOURCES.items() for name in names}

__all__ = ["SceneArrays", "SceneError", "SceneWarning", "Scene", "FrozenScene", "ShapeRecord",
           "perspective_camera", "resize_camera", "default_camera", "MeshData", "load_mesh",
           "load_mitsuba", "parse_mitsuba", "builtin_names", "describe_builtin", "load", "load_builtin",
           "scene_info", "format_info"]


def __getattr__(name):
    mod = _MODULE_OF.get(name)
    if mod is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{mod}"), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
