"""Signed distance functions and distance-aided ray marching (sphere tracing).

Lecture §5 ("Функции расстояния, D = f(x, y, z), Distance-Aided Ray Marching"): a surface is
the zero set of a function ``f`` that bounds the distance to it, ``|f(p)| <= dist(p, surface)``;
a ray advances by ``f`` because the ball of that radius around the current point holds no
surface [Hart96]. Everything a ray marcher needs is here:

* distance kernels of the analytic shapes (sphere, box, rounded box, torus, plane, capsule),
  the operators (union = min, intersection = max, subtraction, smooth union, rounding, shells,
  domain repetition, affine transforms) [Hart96, Quilez] and two fractal distance
  estimators, the power-8 Mandelbulb and the Menger sponge;
* an *encoding* of an SDF object as one flat float64 row: a postfix program of opcodes and
  parameters that :func:`sdf_eval` interprets with fixed-size value and point stacks (no
  recursion, no objects), so SDF objects live in :class:`~raylab.scene.arrays.SceneArrays`
  beside triangles and spheres (``sdf_code``, ``sdf_lo``, ``sdf_hi``) and every integrator can
  hit them through the BVH (:func:`intersect_sdf_prim`, :func:`sdf_prim_normal`);
* sphere tracing with a documented stopping rule and optional over-relaxation [Keinert14]
  (:func:`sphere_trace`), normals from the gradient (central differences or the tetrahedral
  stencil), Quilez's soft-shadow estimate ``min k*h/t`` (:func:`soft_shadow`) and its
  two-sided variant (:func:`soft_shadow_smooth`);
* a debug check that catches a distance function that is *not* a bound (an overshooting step
  or a Lipschitz constant above 1) and reports it as :class:`SDFBoundError` instead of
  rendering garbage (:func:`check_sdf`, the ``debug=True`` encoding, :func:`raise_on_violations`).

The package has one module per job, and this file re-exports every public name of them
(``from raylab.geometry.sdf import X`` is the import path to use):

* :mod:`~raylab.geometry.sdf.encoding`: the row format (header words, opcodes, march outcomes)
  and the errors;
* :mod:`~raylab.geometry.sdf.shapes`: distance kernels of the analytic shapes and the operators;
* :mod:`~raylab.geometry.sdf.fractals`: the Mandelbulb and Menger distance estimators;
* :mod:`~raylab.geometry.sdf.evaluate`: the interpreter :func:`sdf_eval` and gradient normals;
* :mod:`~raylab.geometry.sdf.march`: sphere tracing, the scene-primitive queries, soft shadows;
* :mod:`~raylab.geometry.sdf.check`: the debug kernels and the violation counters;
* :mod:`~raylab.geometry.sdf.builder`: the Python :class:`SDF` expression tree, its
  constructors, :meth:`SDF.encode`, :func:`check_sdf`, :func:`stack_rows`, :func:`scene_row`.

Python constructors build a small expression tree and validate it::

    from raylab.geometry import sdf
    obj = sdf.smooth_union(sdf.sphere(1.0), sdf.translate(sdf.box((0.5, 0.5, 0.5)), (1, 0, 0)), k=0.3)
    row, lo, hi = obj.encode()          # validated, bounded, checked (raises SDFBoundError if not a bound)

Row layout (``SDF_HEADER`` = 18 header words, then the program)
------------------------------------------------------------------
=====  =================================================================================
word   meaning
=====  =================================================================================
0      ``n``: number of words used (header + program); words ``n..K-1`` are padding (0)
1      value-stack depth the program needs (<= ``SDF_STACK``)
2      point-stack depth the program needs (<= ``SDF_PSTACK``)
3      ``eps_rel``: relative hit epsilon (see the stopping rule)
4      ``eps_abs``: absolute hit epsilon
5      ``max_steps``: step bound of the march
6      ``omega``: over-relaxation factor in [1, 2) (1 = plain sphere tracing) [Keinert14]
7      normal stencil: 0 central differences (6 evaluations), 1 tetrahedral (4)
8      ``normal_h``: finite-difference step of the normal
9      debug flag: 1 = check every step for a Lipschitz violation while rendering
10     Lipschitz tolerance of the debug check (relative, e.g. 1e-3)
11     violation counter (written by the kernels in debug mode; read by :func:`raise_on_violations`)
12-14  point of the first recorded violation
15     worst observed ratio ``|f(q) - f(p)| / |q - p|`` (> 1 means not a bound)
16     slack ``kappa`` of the debug checks, in units of the hit tolerance ``eps(t)``
17     format version (1)
18..   the program: opcodes (``OP_*``) each followed by its parameters
=====  =================================================================================

A row has any length ``K >= n``; :meth:`SDF.encode` returns ``max(SDF_ROW, n)`` words and
:func:`stack_rows` zero-pads rows of different lengths into one ``(D, K)`` table (a zero word
is ``OP_END``, so padding ends the program).

Program semantics. Leaves push the distance of a shape at the *current point* (the top of the
point stack); binary operators pop two values and push one; ``OP_PUSH_AFFINE`` /
``OP_PUSH_REPEAT`` push a transformed point before the operand's code, and the matching
``OP_POP_*`` after it pops the point and corrects the value (the Lipschitz factor of an affine
map; a repetition jumps back and reruns its operand in the neighbour cells, keeping the
minimum). Parameters per opcode:

=================  ====================================================================
``OP_SPHERE``      r
``OP_BOX``         half extents bx, by, bz
``OP_ROUNDBOX``    half extents bx, by, bz (of the rounded box), corner radius r
``OP_TORUS``       R (ring radius, in the xz plane), r (tube radius); axis y
``OP_PLANE``       unit normal nx, ny, nz, offset h (surface n.p = h, solid below)
``OP_CAPSULE``     a (3), b (3), r
``OP_MANDELBULB``  power, iterations, bailout
``OP_MENGER``      iterations (sponge in [-1, 1]^3)
``OP_UNION``       -- (min)
``OP_INTERSECT``   -- (max)
``OP_SUBTRACT``    -- (max(a, -b): a minus b)
``OP_SMOOTH_UNION`` k (polynomial smooth min [Quilez])
``OP_ROUND``       r (f - r)
``OP_SHELL``       thickness w (|f| - w)
``OP_SCALE_DIST``  c (c * f: c <= 1 keeps a bound, c > 1 breaks it; for the debug demos)
``OP_PUSH_AFFINE`` inverse linear part (9, row-major), translation (3): q = A^-1 (p - t)
``OP_POP_AFFINE``  sigma_min(A): f = sigma_min(A) * f_child(q)
``OP_PUSH_REPEAT`` period (3; 0 = no repetition on that axis), half count (3; -1 = infinite)
``OP_POP_REPEAT``  period (3), half count (3); jumps back to run the operand for each
                   neighbour cell (2^k runs for k repeated axes)
=================  ====================================================================

Stopping rule of the march
--------------------------
At ray parameter ``t`` the hit tolerance is ``eps(t) = eps_abs + eps_rel * t``: it grows with
the distance like a pixel's footprint (cone) so far surfaces do not cost more steps than
they are worth [Hart96 §4; Keinert14 §3]. The march reports a hit when the (signed, side-
corrected) distance drops below ``eps(t)``, a miss when ``t`` leaves ``[t0, t1]`` (the ray
interval clipped to the object's box) or after ``max_steps`` evaluations (Hart's step bound;
counted as a miss). A hit is then refined by at most two safeguarded Newton steps along the
ray, so a hit point lies on the surface to about 1e-8 for smooth surfaces (a refinement that
does not reduce ``|f|`` is rejected). A ray whose origin lies on the surface (``|f(o)| <
eps``, e.g. a reflected, refracted or shadow ray spawned there) first marches off the
surface on the side it is heading into, with a minimum step of ``eps``, before hits count.
Over-relaxation steps ``omega * f``; when the unbounding spheres of two successive points do
not overlap (``|f_i| + |f_{i-1}| < step``) the step could have jumped a surface, so the march
returns to the last safe point, takes the plain step and continues with ``omega = 1``
[Keinert14, Alg. 1]; with a valid bound the over-relaxed march therefore never skips a
surface either.

References
----------
.. [Hart96] J. C. Hart, "Sphere tracing: a geometric method for the antialiased ray tracing of
   implicit surfaces", The Visual Computer 12(10), 1996.
.. [Keinert14] B. Keinert, H. Schaefer, J. Korndoerfer, U. Ganse, M. Stamminger, "Enhanced
   sphere tracing", STAG 2014.
.. [Quilez] I. Quilez, "distance functions", "smooth minimum", "soft shadows in raymarched SDFs"
   (iquilezles.org/articles), 2008-2020.
.. [Hart89] J. C. Hart, D. J. Sandin, L. H. Kauffman, "Ray tracing deterministic 3-D fractals",
   SIGGRAPH 1989 (distance estimators of fractals).
"""
from raylab.geometry.sdf.encoding import (H_DEBUG, H_EPS_ABS, H_EPS_REL, H_LIP_TOL, H_MAX_STEPS, H_N, H_NORMAL_H,
                                          H_NORMAL_MODE, H_OMEGA, H_PDEPTH, H_SLACK, H_VDEPTH, H_VERSION,
                                          H_VIOL_COUNT, H_VIOL_P, H_VIOL_RATIO, NORMAL_CENTRAL, NORMAL_TETRA, OP_BOX,
                                          OP_CAPSULE, OP_END, OP_INTERSECT, OP_MANDELBULB, OP_MENGER, OP_PLANE,
                                          OP_POP_AFFINE, OP_POP_REPEAT, OP_PUSH_AFFINE, OP_PUSH_REPEAT, OP_ROUND,
                                          OP_ROUNDBOX, OP_SCALE_DIST, OP_SHELL, OP_SMOOTH_UNION, OP_SPHERE,
                                          OP_SUBTRACT, OP_TORUS, OP_UNION, SDF_HEADER, SDF_PSTACK, SDF_ROW, SDF_STACK,
                                          SDF_VERSION, SDFBoundError, SDFError, STATUS_HIT, STATUS_MAX_STEPS,
                                          STATUS_MISS, STATUS_NOT_BOUND)
from raylab.geometry.sdf.shapes import (op_intersection, op_smooth_union, op_subtraction, op_union, repeat_cell,
                                        sd_box, sd_capsule, sd_plane, sd_round_box, sd_sphere, sd_torus)
from raylab.geometry.sdf.fractals import de_mandelbulb, de_menger
from raylab.geometry.sdf.evaluate import sdf_eval, sdf_eval_points, sdf_gradient, sdf_normal, sdf_scratch
from raylab.geometry.sdf.march import (intersect_sdf_prim, ray_box, sdf_intersect, sdf_prim_normal, soft_shadow,
                                       soft_shadow_smooth, sphere_trace)
from raylab.geometry.sdf.check import raise_on_violations, reset_violations
from raylab.geometry.sdf.builder import (affine, box, capsule, check_sdf, intersection, mandelbulb, menger, plane,
                                         repeat, rotate, round_, rounded_box, scale, scale_distance, scene_row, SDF,
                                         shell, smooth_union, sphere, stack_rows, subtraction, torus, translate,
                                         union)

__all__ = [
    "SDF", "SDFError", "SDFBoundError", "SDF_ROW", "SDF_HEADER", "SDF_STACK", "SDF_PSTACK",
    "sphere", "box", "rounded_box", "torus", "plane", "capsule", "mandelbulb", "menger",
    "union", "intersection", "subtraction", "smooth_union", "round_", "shell", "scale_distance",
    "affine", "translate", "rotate", "scale", "repeat",
    "sd_sphere", "sd_box", "sd_round_box", "sd_torus", "sd_plane", "sd_capsule",
    "op_union", "op_intersection", "op_subtraction", "op_smooth_union", "de_mandelbulb", "de_menger",
    "sdf_eval", "sdf_eval_points", "sdf_scratch", "sdf_gradient", "sdf_normal", "sphere_trace",
    "sdf_intersect", "ray_box", "intersect_sdf_prim", "sdf_prim_normal", "soft_shadow", "soft_shadow_smooth",
    "check_sdf", "raise_on_violations", "reset_violations", "stack_rows", "scene_row",
]
