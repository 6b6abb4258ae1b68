"""The reference of the ``gap`` scene (lecture §13): a long BDPT render, cached for ``raylab bench``.

``raylab bench --suite mlt`` compares pt-mis, bdpt, pssmlt and erpt on the room lit through a
slit against this render. It is a benchmark, not a test: BDPT for ``ref_time`` seconds (the
suite's, 900 by default) at the scene's 256×256, cached under ``~/.cache/raylab/references``
with the key the bench looks up (scene, size, integrator, budget, seed), so the bench finds it
instead of rendering it again. Its own standard error is stored and enters the bench's
``mse_over_var`` and ``ref_floor``.

    PYTHONPATH=. [NUMBA_NUM_THREADS=1] python benchmarks/make_gap_reference.py [--time SECONDS]

(``NUMBA_NUM_THREADS`` limits the cores it takes; the result does not depend on it.)
"""
import argparse

from raylab.bench.references import make_reference
from raylab.bench.suite import SUITES
from raylab.scene import load


def main(argv=None):
    suite = SUITES["mlt"]
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--time", type=float, default=suite["ref_time"],
                   help="seconds of BDPT (the bench looks up the suite's ref_time)")
    args = p.parse_args(argv)
    fr = load("gap")
    ref = make_reference("gap", width=fr.settings["width"], height=fr.settings["height"],
                         integrator=suite["ref_integrator"], time=args.time, progress=True)
    print(f"gap reference: {ref.source}; mean {ref.image.mean():.4f}, "
          f"median relative se {float((ref.stderr / (ref.image + 1e-9)).mean()):.4f}")


if __name__ == "__main__":
    main()
