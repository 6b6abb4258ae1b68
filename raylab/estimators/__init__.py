"""Monte Carlo estimators (Lecture §7), running statistics and the stopping rule (§9), and
Russian roulette."""
from raylab.estimators.montecarlo import (MCEstimate, integrate_importance, integrate_uniform,
                                          mc_importance, mc_uniform, mean_and_stderr, rmse_vs_n)
from raylab.estimators.roulette import (rr_random_walk, rr_survival_probability,
                                        russian_roulette)
from raylab.estimators.stats import (StopResult, estimate_until, running_mean, running_mean_update,
                                     running_stats, should_stop, stderr_from_sums,
                                     stderr_from_sums_array, stop_mask, variance_from_sums,
                                     variance_from_sums_array)

__all__ = [name for name in dir() if not name.startswith("_")]
