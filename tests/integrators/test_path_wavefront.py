"""The streamed path pass (``wavefront=True``, ``raylab.integrators._pathwave``) renders the image
of the one-path pass bit for bit: every PT variant, lights with and without next-event
estimation, glass, an environment, spheres, depth limits, at one and two threads."""
import numpy as np
import pytest

from raylab.render import render

SCENES = ["cornell", "caustic", "cornell-point", "furnace-env", "cornell-spheres", "teapot-in-stadium"]


def _image(scene, integrator, wavefront, threads=2, **kw):
    r = render(scene, integrator, spp=3, width=24, height=24, seed=7, threads=threads, progress=False,
               wavefront=wavefront, **kw)
    return r.image, r.rays


@pytest.mark.parametrize("scene", SCENES)
@pytest.mark.parametrize("integrator", ["pt-mis", "pt-nee", "pt-cosine", "pt-uniform"])
def test_streamed_pass_is_the_one_path_pass(scene, integrator):
    one, rays_one = _image(scene, integrator, False)
    wave, rays_wave = _image(scene, integrator, True)
    assert rays_wave == rays_one
    assert np.array_equal(wave, one)
    assert np.isfinite(one).all()
    if integrator == "pt-mis":     # pt-cosine and pt-uniform cannot reach cornell-point's point light
        assert one.max() > 0.0


@pytest.mark.parametrize("max_depth", [1, 2, 3, 8])
def test_streamed_pass_keeps_the_depth_convention(max_depth):
    one, _ = _image("cornell-glass", "pt-mis", False, max_depth=max_depth)
    wave, _ = _image("cornell-glass", "pt-mis", True, max_depth=max_depth)
    assert np.array_equal(wave, one)


def test_streamed_pass_is_the_same_at_any_thread_count():
    a, _ = _image("cornell", "pt-mis", True, threads=1)
    b, _ = _image("cornell", "pt-mis", True, threads=2)
    c, _ = _image("cornell", "pt-mis", True, threads=2, chunk=7)    # blocks of 7 pixels
    assert np.array_equal(a, b)
    assert np.array_equal(a, c)


def test_wavefront_option_is_checked():
    with pytest.raises(ValueError, match="wavefront must be true or false"):
        render("cornell", "pt-mis", spp=1, width=8, height=8, progress=False, wavefront="yes")
