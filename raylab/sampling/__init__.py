"""Sampling (Lecture §8, §11 and the plan's "стратегии сэмплирования"): warps with pdfs and
inverses (``warp``), samplers behind one interface (``sampler``: independent, stratified,
Halton, Sobol, and the primary-sample-space kind that reads a Markov chain's vector), the
chain's mutations (``pss``), the raw low-discrepancy sequences (``qmc``) and MIS weights (``mis``)."""
from raylab.sampling.mis import balance_heuristic, mis_weight, mis_weights, power_heuristic
from raylab.sampling.pss import large_step, small_step
from raylab.sampling.qmc import (N_PRIMES, PRIMES, halton, nested_uniform_scramble,
                                 owen_scrambled_radical_inverse, radical_inverse, sobol_2d_owen,
                                 sobol_u32)
from raylab.sampling.sampler import (SAMPLER_HALTON, SAMPLER_INDEPENDENT, SAMPLER_NAMES,
                                     SAMPLER_PSS, SAMPLER_SOBOL, SAMPLER_STRATIFIED, PSSSampler,
                                     Sampler, make_pss_sampler, make_sampler, pss_column, sample_1d,
                                     sample_2d, sample_points)
from raylab.sampling.warp import (WARP_NAMES, cosine_hemisphere_pdf, invert_cosine_hemisphere_sample,
                                  invert_phong_lobe_lecture_sample, invert_phong_lobe_sample,
                                  invert_sphere_cone_sample, invert_spherical_cap_sample,
                                  invert_uniform_disk_concentric_sample,
                                  invert_uniform_hemisphere_sample, invert_uniform_rectangle_sample,
                                  invert_uniform_sphere_sample, invert_uniform_triangle_sample,
                                  lecture_lobe_frame, phong_lobe_lecture_pdf, phong_lobe_pdf,
                                  sample_cosine_hemisphere, sample_phong_lobe,
                                  sample_phong_lobe_lecture, sample_sphere_cone,
                                  sample_spherical_cap, sample_uniform_disk_concentric,
                                  sample_uniform_hemisphere, sample_uniform_rectangle,
                                  sample_uniform_sphere, sample_uniform_triangle, sphere_cone,
                                  sphere_cone_pdf, spherical_cap_pdf, uniform_disk_pdf,
                                  uniform_hemisphere_pdf, uniform_rectangle_pdf, uniform_sphere_pdf,
                                  uniform_triangle_pdf, warp_invert, warp_pdf, warp_sample)

__all__ = [name for name in dir() if not name.startswith("_")]
