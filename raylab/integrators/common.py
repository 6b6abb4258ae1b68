"""Shared per-sample helpers of every integrator, and the pattern of a render pass.

Lecture §9 ("what to accumulate and when to stop"): a pixel keeps the sum of its samples and
the sum of their squares, so its mean, its sample variance D and its standard error
σ = sqrt(D / n) can be read at any time. Lecture §17: the pass is parallel over pixels (a
work queue of pixel blocks, :func:`raylab._jit.parallel_blocks`); because each pixel's samples
are numbered by the pixel's own sample count and the random numbers depend only on (seed,
pixel, sample index, dimension), the image is the same for any number of threads.

Writing an integrator pass
--------------------------
Numba does not cache a dispatcher passed as an argument, nor a closure made by a factory, so
there is no generic pass that takes a radiance function. Each integrator module writes its own
small block kernel and per-pixel loop around its own module-level radiance function::

    @njit(inline="always")
    def my_radiance(scene, smp, pixel, index, o, d, params):   # dims 2, 3, ... -> (RGB, rays)
        ...

    @njit
    def my_pixel(scene, cam, smp, params, pixel, start, n, acc_sum, acc_sq, acc_bad, acc_rays):
        for j in range(n):
            index = start + j                   # the pixel's own sample counter
            o, d = camera_sample(cam, smp, pixel, index)        # dims 0, 1
            L, rays = my_radiance(scene, smp, pixel, index, o, d, params)
            accumulate(acc_sum, acc_sq, acc_bad, pixel, L)
            acc_rays[pixel] += rays             # rays traced, for the benchmarks

    @njit
    def _my_blocks(scene, cam, smp, params, pix, start, n, counter, size, acc_sum, acc_sq, acc_bad, acc_rays):
        lo, hi = take_block(counter, size, pix.shape[0])    # this thread's next block of pixels
        while lo < hi:
            for k in range(lo, hi):             # a listed pixel is in one block only: no write races
                my_pixel(scene, cam, smp, params, pix[k], start[k], n, acc_sum, acc_sq, acc_bad, acc_rays)
            lo, hi = take_block(counter, size, pix.shape[0])

    my_pass = block_pass(_my_blocks, "Render pass of my integrator.")

(``block_pass`` and ``take_block`` from :mod:`raylab._jit`; a ``@pjit`` function with a
``prange`` loop over the pixels fulfils the same contract, as ``examples/my_integrator.py`` shows)
and the module registers it::

    register(Integrator("my", my_pass, make_my_params, unbiased=True, description="..."))

Why three levels (measured on the AOVs, cornell 128², 1 thread): with the radiance function
called, not inlined, a ``normals`` sample took twice as long (1.5 vs 3.0 M samples/s) — a
Numba call passes the ``SceneArrays`` tuple (≈ 30 arrays, hundreds of scalars) as flattened
arguments, and LLVM does not inline a function that big. ``inline="always"`` inlines at Numba's
IR level, into the per-pixel function, which the block kernel calls once per pixel (in a
``prange`` body that inlining trips Numba's parfor array analysis, "Dimension mismatch"). For the same reason ``camera_sample`` and ``accumulate`` are plain
``@njit`` (small arguments: LLVM inlines them).

``raylab/integrators/aov.py`` is the worked example. The renderer decides which pixels a pass
covers and how many samples each gets; the pass must not keep any other state.

"Skip what a scene doesn't need"
--------------------------------
:func:`scene_features` summarises what a frozen scene contains (emitters next-event estimation
can sample, delta or transmissive BSDFs, an environment, ...). The renderer hands it to
``make_params`` as ``opts["features"]`` so an integrator can put flags in its parameters (or pick
a specialised pass) instead of testing per ray for things the scene does not have.
"""

import numpy as np

from raylab._jit import njit
from raylab.camera import generate_ray
from raylab.film import accumulate  # noqa: F401  (the per-sample accumulation, lecture §9)
from raylab.sampling.sampler import sample_2d
from raylab.scene.arrays import (EM_AREA_SPHERE, EM_AREA_TRI, EM_CONSTANT, EM_DIRECTIONAL, EM_POINT,
                                 EM_SPOT, LOBE_DELTA, LOBE_GLOSSY, LOBE_TRANSMISSION, MAT_DIFFUSE, MAT_NAMES)

STANDARD_OPTS = ("max_depth", "rr_depth", "features")
"""Keys the renderer always puts into the ``opts`` given to ``make_params``."""


@njit
def camera_sample(cam, smp, pixel, index):
    """Primary ray of sample ``index`` of flat pixel ``pixel`` (= y·W + x).

    The sub-pixel position comes from the sampler's dimensions 0 and 1 and the film position is
    (x + u, y + v): a box filter, so a pixel is the plain mean of its samples, as Mitsuba's
    ``box`` rfilter (and the references in ``shared/refs``) use.

    Parameters
    ----------
    cam : Camera
    smp : Sampler
    pixel : int
        Flat pixel id; also the sampler's stream.
    index : int
        Sample index within the pixel.

    Returns
    -------
    (o, d) : tuple of 3-tuples
        Ray origin on the near plane and unit direction (``raylab.camera.generate_ray``).

    Notes
    -----
    Lecture §1 (eye rays) with the jitter of §9's Monte Carlo pixel estimate.
    """
    y = pixel // cam.width
    x = pixel - y * cam.width
    u, v = sample_2d(smp, pixel, index, np.int64(0))
    return generate_ray(cam, x + u, y + v)


def _used_materials(arrays):
    """Material rows referenced by at least one primitive."""
    if arrays.prim_mat.shape[0] == 0:
        return np.zeros(0, dtype=np.int64)
    used = np.unique(np.asarray(arrays.prim_mat, dtype=np.int64))
    return used[(used >= 0) & (used < arrays.mat_type.shape[0])]


def scene_features(frozen):
    """What a frozen scene contains, for specialising integrators on it.

    Parameters
    ----------
    frozen : FrozenScene or SceneArrays

    Returns
    -------
    dict
        Plain Python values:

        ``n_emitters`` (rows of the emitter table), ``has_lights_for_nee`` (an emitter
        next-event estimation can sample: any row of the selection CDF with positive
        probability), ``has_area_lights``, ``has_delta_lights`` (point, spot, directional:
        reachable only by NEE), ``has_env`` (a constant environment), ``has_delta_bsdfs`` (a
        used material with a delta lobe: mirror, smooth or thin glass, plastic's coating, the
        lecture material's mirror/transmission), ``has_transmission`` (a used material that
        refracts or transmits), ``has_glossy`` (Phong, GGX, the lecture material's lobe),
        ``all_diffuse`` (every used material is Lambertian), ``material_types`` (sorted names
        of the used material types), ``n_triangles``, ``n_spheres``, ``n_sdf``.

    Notes
    -----
    Computed from the arrays (the ground truth the kernels see) rather than from the loader's
    description, so it is right for scenes built in Python as well as for loaded ones; the BSDF
    flags are the union of the used materials' ``mat_lobes`` (``raylab.scene.arrays.LOBE_*``).
    """
    a = getattr(frozen, "arrays", frozen)
    em_type = np.asarray(a.em_type)
    pmf = np.asarray(a.em_pmf, dtype=np.float64)
    used = _used_materials(a)
    types = np.asarray(a.mat_type)[used]
    lobes = np.bitwise_or.reduce(np.asarray(a.mat_lobes)[used]) if used.size else 0
    return {
        "n_emitters": int(em_type.shape[0]),
        "has_lights_for_nee": bool(em_type.shape[0] > 0 and np.any(pmf > 0.0)),
        "has_area_lights": bool(np.any((em_type == EM_AREA_TRI) | (em_type == EM_AREA_SPHERE))),
        "has_delta_lights": bool(np.any((em_type == EM_POINT) | (em_type == EM_SPOT)
                                        | (em_type == EM_DIRECTIONAL))),
        "has_env": bool(int(a.env_em) >= 0 or np.any(em_type == EM_CONSTANT)),
        "has_delta_bsdfs": bool(lobes & LOBE_DELTA),
        "has_transmission": bool(lobes & LOBE_TRANSMISSION),
        "has_glossy": bool(lobes & LOBE_GLOSSY),
        "all_diffuse": bool(types.size > 0 and np.all(types == MAT_DIFFUSE)),
        "material_types": sorted({MAT_NAMES[int(t)] for t in types if 0 <= int(t) < len(MAT_NAMES)}),
        "n_triangles": int(a.tri_p0.shape[0]),
        "n_spheres": int(a.sph_c.shape[0]),
        "n_sdf": int(a.sdf_code.shape[0]),
    }


def resolve_depths(frozen, opts, name):
    """(max_depth, rr_depth): ``opts`` (when not None) over ``frozen.settings`` over Mitsuba's
    defaults (-1 and 5), checked: ``ValueError`` naming the integrator for a non-integer,
    max_depth < -1 or rr_depth < 1."""
    settings = getattr(frozen, "settings", None) or {}
    max_depth = opts.get("max_depth")
    if max_depth is None:
        max_depth = settings.get("max_depth", -1)
    rr_depth = opts.get("rr_depth")
    if rr_depth is None:
        rr_depth = settings.get("rr_depth", 5)
    for what, v in (("max_depth", max_depth), ("rr_depth", rr_depth)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
            raise ValueError(f"{name}: {what} must be an integer, got {v!r}")
    if int(max_depth) < -1:
        raise ValueError(f"{name}: max_depth must be -1 (unlimited) or >= 0, got {max_depth}")
    if int(rr_depth) < 1:
        raise ValueError(f"{name}: rr_depth must be >= 1, got {rr_depth}")
    return int(max_depth), int(rr_depth)


def check_opts(opts, allowed, integrator):
    """Raise ``ValueError`` if ``opts`` has a key that is neither standard nor in ``allowed``.

    ``make_params`` functions call this so a mistyped option is an error, not a silent no-op.
    """
    unknown = sorted(k for k in opts if k not in STANDARD_OPTS and k not in allowed)
    if unknown:
        known = ", ".join(sorted(allowed)) or "none"
        raise ValueError(f"integrator {integrator!r} has no option {', '.join(map(repr, unknown))} "
                         f"(its options: {known})")
