"""raylab: the ray-tracing methods of the lecture "Methods for computing the illumination
integral based on ray tracing" (Frolov & Ignatenko) as NumPy/Numba kernels."""
__version__ = "0.1.0"
