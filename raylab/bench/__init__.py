"""Benchmarks: run time against error for every integrator, scene and budget (``raylab bench``).

``run_bench`` renders scenes × integrators × budgets × seeds and measures each point against a
reference (``references``); ``metrics`` holds the error measures and ``plots`` the figures and the
efficiency table. ``accel`` measures ray throughput of the acceleration structures.
"""
from raylab.bench.metrics import (block_mean, block_se, chi2_per_pixel, efficiency, expected_relmse,
                                  mean_rel_se, mse_over_variance, relmse, relmse_floor, rmse)
from raylab.bench.references import Reference, find_shared_reference, load_reference_file, make_reference
from raylab.bench.suite import SUITES, BenchResult, run_bench

__all__ = ["rmse", "relmse", "relmse_floor", "expected_relmse", "chi2_per_pixel", "mean_rel_se", "mse_over_variance", "efficiency",
           "block_mean", "block_se", "Reference", "find_shared_reference", "load_reference_file",
           "make_reference", "SUITES", "BenchResult", "run_bench"]
