"""Core kernels: small vector math on 3-tuples, orthonormal frames, counter-based RNG."""
