"""Integrators, found by name in :mod:`raylab.integrators.registry`.

Importing this package imports every integrator module, and each module registers its
integrators: ``aov`` (normals, albedo, depth, ao), ``path`` (pt-uniform, pt-cosine, pt-nee,
pt-mis), ``whitted``, ``bdpt`` (bdpt, pt-lt), ``light`` (lt), ``photon`` (pm), ``ppm`` (ppm, sppm, pt-ppm),
``mlt`` (pssmlt), ``erpt``, ``irrcache`` (ic, ic-fg, pm-fg-ic-ppm). A new method adds its module to the list
below.
"""
from raylab.integrators import registry  # noqa: F401  (first: the modules register into it)
from raylab.integrators import aov  # noqa: F401
from raylab.integrators import path  # noqa: F401
from raylab.integrators import whitted  # noqa: F401
from raylab.integrators import bdpt  # noqa: F401
from raylab.integrators import light  # noqa: F401
from raylab.integrators import photon  # noqa: F401
from raylab.integrators import ppm  # noqa: F401
from raylab.integrators import irrcache  # noqa: F401
from raylab.integrators import mlt  # noqa: F401
from raylab.integrators import erpt  # noqa: F401
