"""Write your own integrator, register it by name, render with it and benchmark it against pt-mis.

    python examples/my_integrator.py [--fast] [--out DIR]

``my-bsdf-pt`` is the lecture's Algorithm 3 written from raylab's public kernels: a path that
follows the BSDF's own samples (``bsdf_sample``) and counts the light it runs into (``emitted``,
``env_radiance``), with no shadow rays and no Russian roulette. Registered with
:func:`raylab.integrators.registry.register`, it is a name like any other: ``render(...,
integrator="my-bsdf-pt")``, ``raylab render --integrator my-bsdf-pt`` after importing this file,
and the benchmark below. The render-pass contract (arguments, sample numbering, accumulators) is
in the docstring of :mod:`raylab.integrators.registry`.

The script then renders the Cornell box with it and with ``pt-mis`` at the same time budget,
checks that both estimate the same image (a z-test on the image mean) and prints how much
noisier BSDF sampling alone is (mean σ/μ, relMSE against the Mitsuba reference when present).
Copy the file, change ``my_radiance``, keep the rest.
"""
import argparse
import math
import pathlib
from typing import NamedTuple

import numpy as np
from numba import prange

from raylab._jit import njit, pjit
from raylab.accel.bvh import intersect
from raylab.camera import camera_tmax
from raylab.core.vec import hadamard, neg
from raylab.geometry.offset import offset_ray_origin
from raylab.geometry.primitives import surface_at
from raylab.integrators.common import accumulate, camera_sample, check_opts
from raylab.integrators.registry import Integrator, register
from raylab.lights.sample import emitted, env_radiance
from raylab.materials.bsdf import bsdf_sample
from raylab.sampling.sampler import sample_1d, sample_2d


class MyParams(NamedTuple):
    max_depth: int              # path segments (Mitsuba's convention: 1 = the lights only)


def make_my_params(frozen, opts):
    """``make_params``: read the options ``render`` passes (max_depth may be None: the scene's)."""
    check_opts(opts, (), "my-bsdf-pt")
    depth = opts.get("max_depth")
    depth = frozen.settings["max_depth"] if depth is None else depth
    return MyParams(16 if depth < 0 else int(depth))


@njit
def my_radiance(scene, cam, smp, params, pixel, index, o, d):
    """One path (Algorithm 3): returns (RGB, rays traced)."""
    beta = (1.0, 1.0, 1.0)
    L = (0.0, 0.0, 0.0)
    rays = 0
    for depth in range(params.max_depth):
        prim, t, b1, b2 = intersect(scene, o, d, 0.0, camera_tmax(cam, d) if depth == 0 else math.inf)
        rays += 1
        if prim < 0:                                     # escaped: the environment (if any)
            Le = env_radiance(scene, d)
            L = (L[0] + beta[0] * Le[0], L[1] + beta[1] * Le[1], L[2] + beta[2] * Le[2])
            break
        p, ng, ns, uv = surface_at(scene, prim, o, d, t, b1, b2)
        wo = neg(d)
        e = scene.prim_light[prim]
        if e >= 0:                                       # m.IsLight: add its emittance
            Le = emitted(scene, e, p, ng, wo)
            L = (L[0] + beta[0] * Le[0], L[1] + beta[1] * Le[1], L[2] + beta[2] * Le[2])
        # newRay.D ← a sample of the BSDF; weight = f·cos/pdf (the lobe choice included)
        dim = 2 + 4 * depth                              # dims 0–1: the pixel jitter
        u_lobe = sample_1d(smp, pixel, index, dim)
        u1, u2 = sample_2d(smp, pixel, index, dim + 1)
        ok, wi, weight, pdf, delta, eta = bsdf_sample(scene, scene.prim_mat[prim], wo, ng, ns, u_lobe, u1, u2, 0)
        if not ok:
            break
        beta = hadamard(beta, weight)
        o = offset_ray_origin(p, ng, wi)
        d = wi
    return L, rays


@pjit
def my_pass(scene, cam, smp, params, pix, start, n, acc_sum, acc_sq, acc_bad, acc_rays):
    """The render pass: ``n`` samples for each listed pixel (contract: raylab.integrators.registry)."""
    for k in prange(pix.shape[0]):
        pixel = pix[k]
        for j in range(n):
            index = start[k] + j
            o, d = camera_sample(cam, smp, pixel, index)
            L, rays = my_radiance(scene, cam, smp, params, pixel, index, o, d)
            accumulate(acc_sum, acc_sq, acc_bad, pixel, L)
            acc_rays[pixel] += rays


MY_INTEGRATOR = register(Integrator(name="my-bsdf-pt", render_pass=my_pass, make_params=make_my_params,
                                    unbiased=True, description="example: BSDF-sampled path tracing (Algorithm 3)"))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out")
    ap.add_argument("--fast", action="store_true", help="32x32, 1 s per integrator")
    args = ap.parse_args(argv)
    from raylab.bench.metrics import relmse
    from raylab.bench.references import find_shared_reference
    from raylab.image import write_image
    from raylab.render import render

    size, budget = (32, 1.0) if args.fast else (128, 10.0)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    ref = find_shared_reference("cornell")
    ref = ref.at_resolution(size, size) if ref is not None else None
    res = {}
    for name in ("my-bsdf-pt", "pt-mis"):
        render("cornell", integrator=name, spp=1, width=8, height=8, progress=False)      # compile first
        r = render("cornell", integrator=name, time=budget, width=size, height=size, seed=1, progress=False)
        e = relmse(r.image, ref.image) if ref is not None else float("nan")
        res[name] = r
        write_image(out / f"cornell_{name}.png", r.image)
        print(f"{name:11s}: {r.samples / size ** 2:6.1f} spp in {r.elapsed:.2f} s, mean σ/μ {r.rel_error:.3f}, "
              f"relMSE {e:.4g} -> {out / f'cornell_{name}.png'}")
    a, b = res["my-bsdf-pt"], res["pt-mis"]
    z = (a.image.mean() - b.image.mean()) / math.sqrt(np.sum(a.stderr ** 2 + b.stderr ** 2) / a.image.size ** 2)
    print(f"same image? image means {a.image.mean():.4f} vs {b.image.mean():.4f}, z = {z:+.2f}; "
          f"at equal time pt-mis is {a.rel_error / b.rel_error:.1f}x less noisy (mean σ/μ)")
    assert abs(z) < 5, "my-bsdf-pt and pt-mis disagree"
    assert b.rel_error < a.rel_error, "pt-mis should be less noisy than BSDF sampling alone"


if __name__ == "__main__":
    main()
