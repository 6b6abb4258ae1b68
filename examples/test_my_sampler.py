"""Check a sampler of your own with raylab's chi-square harness — and watch a wrong pdf fail.

    python examples/test_my_sampler.py

The sampler draws cosine-weighted directions (Malley's method); scored with its true pdf
cos θ / π it passes, scored with the uniform-hemisphere pdf 1 / 2π it fails.
"""
import numpy as np

from raylab.testing.chi2 import ChiSquareTest, SphericalDomain


def my_cosine_sampler(u):
    r, phi = np.sqrt(u[:, 0]), 2 * np.pi * u[:, 1]
    return np.stack([r * np.cos(phi), r * np.sin(phi), np.sqrt(np.maximum(0, 1 - u[:, 0]))], axis=1)


def main():
    right = ChiSquareTest(SphericalDomain(), my_cosine_sampler,
                          lambda w: np.where(w[:, 2] > 0, w[:, 2] / np.pi, 0.0), sample_count=200_000)
    wrong = ChiSquareTest(SphericalDomain(), my_cosine_sampler,
                          lambda w: np.where(w[:, 2] > 0, 1 / (2 * np.pi), 0.0), sample_count=200_000)
    print("cosine pdf :", "pass" if right.run() else "FAIL")
    print("uniform pdf:", "pass" if wrong.run() else "fails, as it should")
    print("\n".join(wrong.message.splitlines()[:3]))


if __name__ == "__main__":
    main()
