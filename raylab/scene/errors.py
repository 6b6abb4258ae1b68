"""Errors and warnings of the scene builder and loaders.

A bad scene gets one :class:`SceneError` whose one-line message names the file, the line and the
element it came from and what was expected, e.g.::

    cbox.xml:57: <shape type="obj">: mesh file 'cube_unit.obj' not found (looked in: /scenes)

Where rendering can go on (a reconstruction filter raylab replaces by the box filter, dropped
degenerate triangles, a camera inside a closed object) the loaders issue a :class:`SceneWarning`
with the same prefix instead. Nothing here ever lets a Numba traceback reach the user: the builder
validates every array before it is frozen.
"""
import os
import sys
import warnings

__all__ = ["SceneError", "SceneWarning", "where", "scene_warn"]


def where(file=None, line=None, element=None):
    """The ``file:line: <element>: `` prefix of a message (parts that are ``None`` are left out)."""
    parts = ""
    if file is not None:
        parts += str(file)
        if line is not None:
            parts += f":{line}"
        parts += ": "
    if element:
        parts += f"{element}: "
    return parts


class SceneError(Exception):
    """A scene that cannot be built or loaded, with a one-line message naming the culprit.

    Parameters
    ----------
    message : str
        What was wrong and what was expected.
    file, line, element : optional
        Where: the scene or mesh file, the 1-based line number and a short rendering of the XML
        element (``<shape type="obj">``). They are kept as attributes for programs and tests.
    """

    def __init__(self, message, file=None, line=None, element=None):
        self.message = str(message)
        self.file = None if file is None else str(file)
        self.line = line
        self.element = element
        super().__init__(where(file, line, element) + self.message)


class SceneWarning(UserWarning):
    """Something raylab renders differently from the file's intent (named, never silent)."""


def scene_warn(message, file=None, line=None, element=None):
    """Issue a :class:`SceneWarning` with the same ``file:line: <element>:`` prefix as errors.

    The warning is attributed to the first caller outside ``raylab.scene`` (the user's
    ``load(...)`` or ``freeze()`` line), not to the loader's internals.
    """
    here = os.path.dirname(os.path.abspath(__file__))
    frame, level = sys._getframe(0), 1
    while frame is not None and os.path.dirname(os.path.abspath(frame.f_code.co_filename)) == here:
        frame, level = frame.f_back, level + 1
    warnings.warn(where(file, line, element) + str(message), SceneWarning, stacklevel=level)
