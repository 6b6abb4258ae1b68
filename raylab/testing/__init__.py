"""Statistical test helpers: the chi-square harness for samplers (``chi2``) and z-tests,
Šidák correction and convergence-slope helpers (``stats``)."""
from raylab.testing.chi2 import (DEFAULT_CHI2_ALPHA, ChiSquareResult, ChiSquareTest, PlanarDomain,
                                 SphericalDomain, assert_chi2, chi2_test)
from raylab.testing.stats import (DEFAULT_ALPHA, assert_mean_close, assert_uniform, image_mean_and_se,
                                  loglog_slope, mean_and_se, rmse, sidak_alpha, uniform_chi2_pvalue, z_test)

__all__ = [name for name in dir() if not name.startswith("_")]
