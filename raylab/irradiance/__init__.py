"""The irradiance cache (lecture §16): records computed from a stratified hemisphere
(:mod:`.hemisphere`) and stored, weighted and interpolated in an octree (:mod:`.cache`). The
integrators that use it are in :mod:`raylab.integrators.irrcache`."""
from raylab.irradiance.cache import (CacheArrays, IrradianceCache, interpolate, interpolate_brute, insert_records,
                                     ward_weight)
from raylab.irradiance.hemisphere import cell_direction, record_from_samples, strata

__all__ = ["CacheArrays", "IrradianceCache", "interpolate", "interpolate_brute", "insert_records", "ward_weight",
           "cell_direction", "record_from_samples", "strata"]
