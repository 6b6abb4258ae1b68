"""Old import path of :mod:`raylab.demos.sdf_render` (the Lecture §5 SDF renders moved there)."""


def __getattr__(name):
    # PEP 562: every name of the moved module, imported on first use
    from raylab.demos import sdf_render
    return getattr(sdf_render, name)
