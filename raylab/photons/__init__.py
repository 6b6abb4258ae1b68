"""The photon store of Lecture §14: a left-balanced kd-tree as an implicit heap, and photon records.

* :mod:`raylab.photons.kdtree` — ``balance`` (the slide's median split on the largest extent,
  stored as a heap: children of slot p at 2p and 2p+1, no pointers), ``knn`` (the slide's
  ``locate_photons`` made iterative: near side first, a max-heap of the k nearest),
  ``radius_search``, their batch drivers, and plain-Python transcriptions of the slide
  (``balance_py``, ``locate_photons_py``, ``locate_trace``) for tests and the lecture script.
* :mod:`raylab.photons.layouts` — the photon records of the slide: float32 (40 bytes), Jensen's
  20-byte record (RGBE power, θ/φ bytes) and the 24-byte record (``encodeNormal``, half colour),
  with jitted encoders and decoders.

This module imports nothing: ``from raylab.photons.kdtree import balance, knn`` compiles only
what it uses.
"""
