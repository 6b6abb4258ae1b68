"""The flattened binary BVH: the layout the builder writes and every traversal reads (Lecture §6).

:mod:`raylab.accel.bvh` builds this tree and :mod:`raylab.accel.wide` collapses it into 4-wide
nodes; both import the layout from here, so the imports go one way
(``layout`` ← ``wide`` ← ``bvh``). The node layout is described in :mod:`raylab.accel.bvh`
("Layout") and mirrored by the ``bvh_*`` fields of :class:`~raylab.scene.arrays.SceneArrays`.
"""
from typing import NamedTuple

import numpy as np

MAX_DEPTH = 60
"""Deepest node level the build creates (deeper subtrees become one leaf)."""


class BVH(NamedTuple):
    """A flattened BVH (depth-first node order); see :mod:`raylab.accel.bvh` for the layout."""
    lo: np.ndarray      # (N, 3) float64 node box min
    hi: np.ndarray      # (N, 3) float64 node box max
    offset: np.ndarray  # (N,) int32 leaf: first index into prims; interior: right child
    count: np.ndarray   # (N,) int32 leaf: number of prims (> 0); interior: 0
    axis: np.ndarray    # (N,) int32 split axis of interior nodes (0 for leaves)
    prims: np.ndarray   # (P,) int32 primitive ids in leaf order
