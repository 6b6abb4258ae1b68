"""Lecture demonstrations built on the kernels; the renderer never imports them.

* :mod:`raylab.demos.acne`: the shadow-acne experiment of Lecture §4 (spawning rules at any scale);
* :mod:`raylab.demos.sdf_render`: stand-alone sphere-tracing renders of one SDF object (Lecture §5).
"""
