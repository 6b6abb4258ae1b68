"""Irradiance-cache benchmark (Lecture §16): octree lookups against brute force, and the time each
method needs to reach a relMSE against ``pt-mis``.

Usage::

    python benchmarks/bench_ic.py                     # cornell 256², pt-mis / ic / ic-fg, relMSE 1e-2
    python benchmarks/bench_ic.py --scene caustic --integrator pt-mis --integrator pm-fg-ic-ppm
    python benchmarks/bench_ic.py --json out.json

Also ``raylab bench-ic``; see ``raylab.bench.irradiance`` for what is measured.
"""
from raylab.bench.irradiance import main

if __name__ == "__main__":
    main()
