"""raylab.literal.bvh: the balanced (median-split) BVH against the SAH BVH, through the same traversal."""
import numpy as np

from raylab.accel.bvh import attach_bvh, build_bvh, scene_from_triangles, trace_binary
from raylab.bench.accel import box_rays, teapot_in_stadium
from raylab.literal.bvh import build_bvh_median, depth_of_leaves, sah_cost


def test_median_tree_is_balanced_and_finds_the_same_hits():
    v = teapot_in_stadium(n_object=1280, n_stadium=200, seed=1)
    lo, hi = v.min(axis=1), v.max(axis=1)
    med = build_bvh_median(lo, hi)
    d = depth_of_leaves(med)
    assert d.max() - d.min() <= 1                         # balanced by count
    assert np.array_equal(np.sort(med.prims), np.arange(len(v)))
    scene = scene_from_triangles(v, reorder=False)
    O, D = box_rays(lo.min(0) * 0.02, hi.max(0) * 0.02, 4000, seed=2)
    a = trace_binary(scene, O, D)
    b = trace_binary(attach_bvh(scene, med), O, D)
    assert np.array_equal(a[0], b[0]) and np.allclose(a[1], b[1])
    assert (a[0] >= 0).mean() > 0.2
    # the lecture's point: built by cost, the tree is cheaper
    assert sah_cost(build_bvh(lo, hi)) < sah_cost(med)
