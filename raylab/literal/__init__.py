"""The lecture's pseudo-code, literally: short plain-Python/NumPy versions of the slides' algorithms.

Each module follows one lecture section and quotes its slide; each function says which fast
raylab kernel computes the same thing, and ``tests/literal/`` checks that the two agree (exactly
for the deterministic ones, statistically for the Monte Carlo ones). These are for reading and
for stepping through in a debugger, not for speed: the lecture scripts print how much slower
they are than the Numba kernels (``lectures/01``, ``02``, ``08``, ``10``).

Where the slide is wrong or ambiguous, the function follows the slide when called with
``slide=True`` and the corrected form otherwise; its docstring has an "On the slide" note.

Modules
-------
:mod:`raylab.literal.vec`       three-component vector helpers on tuples (dot, cross, normalize)
:mod:`raylab.literal.camera`    §1 ``EyeRayDir``
:mod:`raylab.literal.triangle`  §2 Möller–Trumbore and the unit-triangle transform T_Δ
:mod:`raylab.literal.sampling`  §8 ``MapSamplesToSphere``, ``MapSampleToCosineDistribution``,
                                ``GetPerpendicular`` and the fixed-helper frame that fails
:mod:`raylab.literal.lobes`     §8 lobe choice: scalar kd/ks/kt and max-RGB (``Добавляем цвет``)
:mod:`raylab.literal.scene`     a small box scene in plain Python, and the same scene for raylab
:mod:`raylab.literal.path`      §8, §10 ``TracePath``: Algorithms 2, 3 and 4
"""
