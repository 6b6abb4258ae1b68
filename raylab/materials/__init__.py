"""Materials (Lecture §3, §8): Python constructors here, Numba kernels in ``raylab.materials.bsdf``.

``from raylab.materials import diffuse, dielectric, ...`` gives the :class:`MaterialSpec`
constructors of :mod:`raylab.materials.params`; the kernels (``bsdf_eval``, ``bsdf_pdf``,
``bsdf_sample``, ``mat_is_delta``, ``mat_albedo``) are imported from ``raylab.materials.bsdf``
explicitly so that building a scene does not compile anything.
"""
from raylab.materials.params import (DEFAULT_MATERIAL, IOR_TABLE, MaterialSpec, conductor, dielectric, diffuse,
                                     fresnel_diffuse_reflectance, lecture, lookup_ior, phong, plastic,
                                     roughconductor, thindielectric, twosided)

__all__ = ["MaterialSpec", "IOR_TABLE", "DEFAULT_MATERIAL", "lookup_ior", "fresnel_diffuse_reflectance",
           "diffuse", "phong", "conductor", "roughconductor", "dielectric", "thindielectric", "plastic",
           "lecture", "twosided"]
