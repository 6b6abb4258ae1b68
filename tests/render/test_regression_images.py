"""The per-pixel integrators give bit-identical images across the driver's refactoring.

The hashes were computed with raylab at commit 408901f, before the film / schedule / iterative
driver split: the same seed must still give the same bits (the driver only moved, the kernels did
not change). A deliberate change of a kernel's random-number use or arithmetic changes these
images; then update the hashes in the same commit and say why.

The bits depend on the machine's floating point and LLVM code generation; CI runs on the machine
kind these were made on (x86-64 without AVX-512).
"""
import hashlib

import numpy as np
import pytest

from raylab.render import render

EXPECTED = {
    ("pt-mis", "cornell"): "6af7831639287f89579d",
    ("pt-mis", "caustic"): "5d79b828cd9a5de80493",
    ("pt-nee", "cornell"): "d6214c561c083ba0b62e",
    ("pt-nee", "caustic"): "a1c9e591b3f2b4fe731b",
    ("pt-uniform", "cornell"): "a08a789a511e83213502",
    ("pt-uniform", "caustic"): "26b5e00cf3e8bb75e33a",
    ("whitted", "cornell"): "eb71ea089e20ac4da9fc",
    ("whitted", "caustic"): "09ce5e07b2fbd2e1bebd",
    ("ao", "cornell"): "a213d1957c38c59c04ef",
    ("ao", "caustic"): "9d7d6cc50a2129c641d6",
}


def _digest(img):
    return hashlib.sha256(np.ascontiguousarray(img).tobytes()).hexdigest()[:20]


@pytest.mark.parametrize("integrator,scene", sorted(EXPECTED))
def test_same_bits_as_before_the_driver_split(integrator, scene):
    r = render(scene, integrator=integrator, spp=4, width=48, height=48, progress=False, seed=3)
    assert _digest(r.image) == EXPECTED[(integrator, scene)]


def test_adaptive_schedule_same_bits():
    r = render("cornell", integrator="pt-mis", spp=16, width=32, height=32, progress=False, seed=5, adaptive=True)
    assert _digest(r.image) == "a4044f5448ca93dedca2"
