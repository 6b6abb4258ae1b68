"""The integrator registry: every rendering method is found by name here.

DESIGN.md: integrators are looked up by name, so the renderer, the CLI, the benchmarks and the
lecture scripts never list them by hand. Adding a method touches its own module (which calls
:func:`register` at import time) and the import list in ``raylab/integrators/__init__.py``.
An integrator is one of two kinds, which the driver (:func:`raylab.render.render`) serves
alike — budgets (``spp``, ``time``, ``rel_error``), progress, the compile probe and the output:

``kind="pixel"``
    a jitted per-pixel pass that adds a batch of samples into per-pixel float64 sum /
    sum-of-squares buffers (the path tracers, Whitted, the AOVs): the render-pass contract below.
``kind="iterative"``
    a method with its own state and an ``iterate`` step (SmallVCM's ``RunIteration``): light
    tracing and BDPT splatting to a film, photon passes, PPM statistics, Markov chains, a
    growing cache. The iterative contract is below; ``spp`` then counts iterations
    (``Integrator.spp_means`` says what one is).

The iterative contract
----------------------
``method`` is an object with four methods, ``ctx`` a :class:`raylab.render.RenderContext`
(frozen scene, arrays, camera, sampler, params, film, seed):

``init_state(ctx) -> state``
    Allocate the method's state (NamedTuples or objects holding arrays).
``warmup(ctx, state) -> None``
    Run every kernel once on a minimal input (the compile probe: Numba compile or cache load,
    timed as ``compile_time``). It may write into the film; the driver clears it afterwards.
``iterate(ctx, state, i) -> rays``
    Iteration ``i`` (0, 1, ...): write one complete estimate of the image into
    ``ctx.film.frame`` — independent of the other iterations' estimates, so that their spread is
    the image's standard error — and return the rays traced. The driver then commits it
    (``Film.commit``). Random numbers depend on (seed, i, path, dimension) only.
``finish(ctx, state) -> (image, stderr) or None``
    None: the image is the mean of the committed iterations (batch means). A method whose
    iterations are not independent estimates returns its own image and error here.
``extras(ctx, state) -> dict`` (optional)
    What the method reports beyond the image (``RenderResult.extras``).

The render-pass contract
------------------------
``render_pass(scene, cam, smp, params, pix, start, n, acc_sum, acc_sq, acc_bad, acc_rays) -> None``

scene : SceneArrays
cam : Camera
smp : Sampler
params : NamedTuple made by ``make_params(frozen, opts)``
pix : int64[K]
    Flat pixel ids ``y * W + x``; each id appears at most once per call, so the parallel
    loop over ``pix`` never writes one pixel from two threads.
start : int64[K]
    Index of the first sample of each listed pixel (its sample count so far), so a pixel's
    samples are numbered 0, 1, 2, ... whatever the pass sizes: the image depends on the seed
    and the per-pixel sample counts only, never on the thread count or the pass schedule.
n : int
    Samples added to every listed pixel.
acc_sum, acc_sq : float64[H*W, 3]
    Running sum and sum of squares of the samples (lecture §9).
acc_bad : int64[H*W]
    Count of non-finite samples, which are not added (``common.accumulate``).
acc_rays : int64[H*W]
    Rays traced (closest-hit and shadow) for each pixel's samples, for ``raylab bench``.

``make_params(frozen, opts)`` gets the (overridden) ``FrozenScene`` and a dict with at least
``max_depth``, ``rr_depth`` (``None`` when not overridden: use ``frozen.settings``) and
``features`` (``raylab.integrators.common.scene_features(frozen)``) plus the keyword options
the user gave to ``render``; it raises ``ValueError`` for options it does not know.
"""
from dataclasses import dataclass
from typing import Callable

_REGISTRY = {}


@dataclass(frozen=True)
class Integrator:
    """A named rendering method.

    Attributes
    ----------
    name : str
        The name users type (``--integrator NAME``).
    render_pass : callable
        The pass (contract in the module docstring): a module-level ``@pjit`` ``prange`` loop,
        or a function that runs a compiled block kernel over ``raylab._jit.parallel_blocks``
        and names it in its ``kernel`` attribute (the path tracers).
    make_params : callable
        ``make_params(frozen, opts) -> NamedTuple`` of the pass's parameters.
    unbiased : bool
        True if the expected value of every pixel is the exact pixel integral (PT variants,
        LT, BDPT, ...); False for debug AOVs and consistent-but-biased methods.
    description : str
        One line for ``raylab integrators``.
    kind : {"pixel", "iterative"}
        Which contract the integrator follows (module docstring).
    method : object, optional
        The iterative method (``init_state`` / ``warmup`` / ``iterate`` / ``finish``), for
        ``kind="iterative"``.
    spp_means : str
        What ``spp`` counts for this integrator ("samples per pixel", or what an iteration is).
    misses : tuple of str
        Light paths the method cannot render, so the generated tests compare it only where they
        do not matter: ``"specular-seen"`` (what the camera sees through a mirror or glass),
        ``"env-seen"`` (the environment seen directly), ``"delta-light-seen"``. Light tracing
        misses all three; an unbiased method with a non-empty ``misses`` is unbiased on the
        paths it renders.
    consistent : bool
        For a biased method: True if its error still goes to zero as the budget grows
        (progressive photon mapping), False if a bias stays (a photon map with fixed k).
        Unbiased methods are consistent too; the field says it for the others.
    """
    name: str
    render_pass: Callable
    make_params: Callable
    unbiased: bool
    description: str
    kind: str = "pixel"
    method: object = None
    spp_means: str = "samples per pixel"
    misses: tuple = ()
    consistent: bool = False

    def __post_init__(self):
        if self.kind not in ("pixel", "iterative"):
            raise ValueError(f"integrator {self.name!r}: kind must be 'pixel' or 'iterative', got {self.kind!r}")
        if self.kind == "pixel" and self.render_pass is None:
            raise ValueError(f"integrator {self.name!r}: a per-pixel integrator needs a render_pass")
        if self.kind == "iterative":
            for m in ("init_state", "warmup", "iterate", "finish"):
                if not callable(getattr(self.method, m, None)):
                    raise ValueError(f"integrator {self.name!r}: an iterative method needs {m}()")


def register(integrator):
    """Add an :class:`Integrator`; a second, different integrator under the same name is an error."""
    if not isinstance(integrator, Integrator):
        raise TypeError(f"register() takes an Integrator, got {type(integrator).__name__}")
    old = _REGISTRY.get(integrator.name)
    if old is not None and old != integrator:
        raise ValueError(f"an integrator named {integrator.name!r} is already registered")
    _REGISTRY[integrator.name] = integrator
    return integrator


def get(name):
    """The :class:`Integrator` called ``name``; ``ValueError`` naming the known ones otherwise."""
    try:
        return _REGISTRY[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown integrator {name!r}; available: {', '.join(names())}") from None


def names(unbiased=None, kind=None, consistent=None):
    """Sorted names of the registered integrators, optionally only the (un)biased ones, one kind,
    or the (in)consistent ones (an unbiased method counts as consistent)."""
    return sorted(n for n, i in _REGISTRY.items()
                  if (unbiased is None or i.unbiased == unbiased) and (kind is None or i.kind == kind)
                  and (consistent is None or (i.consistent or i.unbiased) == consistent))
