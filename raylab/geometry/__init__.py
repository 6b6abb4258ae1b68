"""Geometry kernels (Lecture §2, §4, §5).

* :mod:`raylab.geometry.triangle` — Möller–Trumbore, Baldwin–Weber, watertight ray–triangle tests;
* :mod:`raylab.geometry.sphere` — robust ray–sphere (Ray Tracing Gems ch. 7), uv, normals;
* :mod:`raylab.geometry.sdf` — signed distance functions and sphere tracing (a package, one module per job);
* :mod:`raylab.geometry.primitives` — one primitive id space: ``intersect_prim``, ``surface_at``,
  ``prim_area``, ``prim_bounds``;
* :mod:`raylab.geometry.offset` — spawning secondary rays without self-intersection
  (``offset_ray_origin``, Wächter & Binder); the shadow-acne experiment is :mod:`raylab.demos.acne`.

Import the submodules directly (``from raylab.geometry.primitives import surface_at``); this package
imports nothing itself, so the kernels' modules can import one another freely.
"""
