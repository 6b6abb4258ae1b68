"""The integrator registry: every rendering method is found by name here.

DESIGN.md: integrators share one contract (a jitted pass that adds a batch of samples into
per-pixel float64 sum / sum-of-squares buffers) and are looked up by name, so the renderer,
the CLI, the benchmarks and the lecture scripts never list them by hand. Adding a method
touches its own module (which calls :func:`register` at import time) and the import list in
``raylab/integrators/__init__.py``.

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
        The module-level ``@pjit`` pass (contract in the module docstring).
    make_params : callable
        ``make_params(frozen, opts) -> NamedTuple`` of the pass's parameters.
    unbiased : bool
        True if the expected value of every pixel is the exact pixel integral (PT variants,
        LT, BDPT, ...); False for debug AOVs and consistent-but-biased methods.
    description : str
        One line for ``raylab integrators``.
    """
    name: str
    render_pass: Callable
    make_params: Callable
    unbiased: bool
    description: str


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


def names():
    """Sorted names of all registered integrators."""
    return sorted(_REGISTRY)
