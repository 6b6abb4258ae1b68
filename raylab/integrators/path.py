"""Path tracing, from the lecture's simplest estimator to the default (Lecture §8, §10, §11).

Four integrators, one loop (:mod:`raylab.integrators._pathcommon`):

``pt-uniform``
    Algorithm 2: the next direction is uniform over the hemisphere of the normal, weighted by
    f·cos/(1/2π); light is found only when a sampled ray hits an emitter. Unbiased but very noisy;
    materials with delta lobes (mirror, glass, plastic's coat) are sampled by their BSDF, since a
    uniform direction never hits a delta lobe.
``pt-cosine``
    Algorithm 3: the direction is drawn from the BSDF (cosine-weighted for Lambert, the lecture's
    lobe selection by max RGB for its kd/ks/kt material), so the weight is the albedo; still
    implicit light hits only. Small lights are found rarely, point lights never.
``pt-nee``
    Algorithm 4: at every non-delta vertex a shadow ray goes to a point sampled on a light
    (next-event estimation), and once the path has met its first non-delta vertex, emitters that
    BSDF-sampled rays run into are no longer counted (the shadow rays already gathered them).
    Emission is still counted where no shadow ray could have found it: seen directly from the
    camera or through mirrors and glass only (camera → specular* → light). Unbiased on diffuse
    scenes; what it loses are exactly the caustic paths diffuse → specular → light, which a
    shadow ray blocked by glass cannot reach ("where did the caustics go?", Lecture §10,
    ``lectures/10_shadow_rays.py``, ``tests/integrators/test_caustics_lost.py``).
``pt-mis`` (the default)
    NEE and BSDF sampling combined with the power heuristic β = 2 [Veach & Guibas 1995]: both
    strategies are counted, each weighted by p²/(p_light² + p_bsdf²) with pdfs in solid angle.
    Caustics come back (through the BSDF-sampled hits) and glossy reflections of small lights
    lose their noise (``lectures/11_mis.py``, the Veach scene).

All four follow Mitsuba 3's ``path`` conventions for ``max_depth`` (segments; 1 = emitters only,
2 = direct light, -1 = unlimited) and Russian roulette (from ``rr_depth`` on), so they can be
compared with the references in ``shared/refs`` (``tests/integrators/test_path_agreement.py``).
Where they fail: every unbiased path tracer is slow on caustics from small lights and on light
reaching the camera only through glass (a light inside a glass bulb); ``pt-nee`` renders those
black.

References
----------
.. [1] J. T. Kajiya, "The rendering equation", SIGGRAPH 1986.
.. [2] E. Veach, L. Guibas, "Optimally combining sampling techniques for Monte Carlo rendering",
       SIGGRAPH 1995.
"""
from functools import partial

from raylab.integrators import registry
from raylab.integrators._pathcommon import (STRATEGY_COSINE, STRATEGY_MIS, STRATEGY_NEE, STRATEGY_NAMES,
                                            STRATEGY_UNIFORM, PathParams, make_path_params, path_pass,
                                            path_pass_mis, trace_path)
from raylab.integrators._pathwave import path_pass_wave

__all__ = ["PathParams", "make_path_params", "path_pass", "path_pass_mis", "path_pass_wave", "pt_pass",
           "trace_path", "STRATEGY_NAMES", "STRATEGY_UNIFORM", "STRATEGY_COSINE", "STRATEGY_NEE", "STRATEGY_MIS",
           "PT_VARIANTS"]

PT_VARIANTS = {
    "pt-uniform": (STRATEGY_UNIFORM, "path tracing, uniform hemisphere sampling, implicit light hits only "
                                     "(Lecture §8, Algorithm 2)"),
    "pt-cosine": (STRATEGY_COSINE, "path tracing, BSDF (cosine) importance sampling, implicit light hits "
                                   "only (Lecture §8, Algorithm 3)"),
    "pt-nee": (STRATEGY_NEE, "path tracing with shadow rays / next-event estimation; loses caustics "
                             "diffuse→specular→light (Lecture §10, Algorithm 4)"),
    "pt-mis": (STRATEGY_MIS, "path tracing, NEE + BSDF sampling with the power heuristic β=2 "
                             "(Lecture §11; Veach & Guibas 1995) — the default"),
}


def _make_params(name, strategy, frozen, opts):
    return make_path_params(frozen, opts, strategy, name)


def pt_pass(scene, cam, smp, params, pix, start, n, acc_sum, acc_sq, acc_bad, acc_rays):
    """Render pass of every PT variant (registry contract): the streamed pass
    (:func:`path_pass_wave`) when ``params.wave``, else one path at a time (:func:`path_pass`);
    the same image bit for bit."""
    (path_pass_wave if params.wave else path_pass)(scene, cam, smp, params, pix, start, n, acc_sum, acc_sq,
                                                   acc_bad, acc_rays)


pt_pass.kernel = path_pass.kernel
pt_pass.kernel_for = lambda params: (path_pass_wave if params.wave else path_pass).kernel


for _name, (_strategy, _desc) in PT_VARIANTS.items():
    registry.register(registry.Integrator(
        name=_name,
        # one pass for all four (strategy is a run-time flag: measured as fast as compiling it in)
        render_pass=pt_pass,
        make_params=partial(_make_params, _name, _strategy),
        unbiased=True,
        description=_desc,
    ))
