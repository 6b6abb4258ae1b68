"""Scenes: the frozen array bundle, the Python builder, Mitsuba 3 XML and mesh loaders, built-ins.

* :class:`Scene` (builder) → :meth:`Scene.freeze` → :class:`FrozenScene` whose ``arrays`` is the
  :class:`~raylab.scene.arrays.SceneArrays` every kernel takes;
* :func:`load` a built-in scene by name (:func:`builtin_names`) or a Mitsuba XML / mesh file;
* :func:`load_mitsuba` (``raylab.scene.mitsuba``), :func:`load_mesh` (``raylab.scene.mesh``);
* :func:`scene_info` / :func:`format_info` (``raylab info``);
* :class:`SceneError` for every bad input, :class:`SceneWarning` where rendering goes on.
"""
from raylab.scene.arrays import SceneArrays
from raylab.scene.errors import SceneError, SceneWarning
from raylab.scene.builder import (FrozenScene, Scene, ShapeRecord, default_camera, perspective_camera,
                                  resize_camera)
from raylab.scene.mesh import MeshData, load_mesh
from raylab.scene.mitsuba import load_mitsuba, parse_mitsuba
from raylab.scene.builtin import builtin_names, describe_builtin, load, load_builtin
from raylab.scene.info import format_info, scene_info

__all__ = ["SceneArrays", "SceneError", "SceneWarning", "Scene", "FrozenScene", "ShapeRecord",
           "perspective_camera", "resize_camera", "default_camera", "MeshData", "load_mesh",
           "load_mitsuba", "parse_mitsuba", "builtin_names", "describe_builtin", "load", "load_builtin",
           "scene_info", "format_info"]
