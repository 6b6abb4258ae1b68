"""Lights (Lecture §3, §10, §12): area (triangle, sphere), point, spot, directional, constant environment.

Kernels in :mod:`raylab.lights.sample`: ``sample_light`` (next-event estimation), ``light_pdf_w``
(MIS), ``emitted``, ``env_radiance``, ``sample_emission`` (light-path starts) with its densities
``emission_pdf`` and the flags ``emitter_is_delta_pos`` / ``emitter_is_delta_dir`` (BDPT). The emitter rows
themselves are written by the scene builder (``raylab.scene``) in the ``EM_*`` layouts of
:mod:`raylab.scene.arrays`.
"""
