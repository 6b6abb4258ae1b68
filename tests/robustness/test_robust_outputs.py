"""Outputs are written atomically: a temporary file in the output's folder renamed over it, so a
failed or interrupted write or render never leaves a half-written image nor changes an existing
one, and no temporary file stays behind."""
import os

import numpy as np
import pytest

import raylab.image as image
from robust_helpers import folder_state, run_cli
from raylab.image import read_image, write_image

IMG = np.full((4, 5, 3), 0.25)


@pytest.mark.parametrize("suffix", [".png", ".pfm", ".npy", ".exr"])
def test_write_replaces_the_file_and_leaves_no_temporary(suffix, tmp_path):
    p = tmp_path / f"img{suffix}"
    p.write_bytes(b"old")
    os.chmod(p, 0o640)
    write_image(p, IMG)
    assert [q.name for q in tmp_path.iterdir()] == [p.name]
    assert read_image(p).shape == (4, 5, 3)
    assert os.stat(p).st_mode & 0o777 == 0o640       # an existing file keeps its permissions


@pytest.mark.parametrize("error", [OSError("disk full"), KeyboardInterrupt()])
@pytest.mark.parametrize("suffix", [".png", ".pfm"])
def test_a_failed_write_changes_nothing(error, suffix, tmp_path, monkeypatch):
    """The writer dies half-way (after writing some bytes): the old file is intact, no temporary."""
    p = tmp_path / f"img{suffix}"
    p.write_bytes(b"old image")
    writer = "_write_png" if suffix == ".png" else "_write_pfm"

    def half_write(path, a):
        with open(path, "wb") as f:
            f.write(b"half")
        raise error
    monkeypatch.setattr(image, writer, half_write)
    with pytest.raises(type(error)):
        write_image(p, IMG)
    assert folder_state(tmp_path) == {p.name: b"old image"}


def test_a_failed_write_of_a_new_file_leaves_nothing(tmp_path, monkeypatch):
    def boom(path, a):
        raise OSError("no space left on device")
    monkeypatch.setattr(image, "_write_png", boom)
    with pytest.raises(OSError):
        write_image(tmp_path / "new.png", IMG)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("error, status", [(ValueError("something went wrong mid-render"), 1),
                                           (KeyboardInterrupt(), 130)])
def test_a_failed_render_leaves_the_outputs_alone(error, status, outdir, monkeypatch):
    """A render that fails (or is interrupted) after it started writes neither -o nor --stderr-out."""
    import raylab.render

    def failing_render(*a, **k):
        raise error
    monkeypatch.setattr(raylab.render, "render", failing_render)
    before = folder_state(outdir)
    code, out, err = run_cli(["render", "cornell", "-o", outdir / "old.png", "--stderr-out", outdir / "se.png",
                              "--spp", "1"])
    assert code == status and "Traceback" not in err
    assert len([ln for ln in err.splitlines() if ln.strip()]) == 1, err
    assert folder_state(outdir) == before


def test_a_failed_stderr_write_keeps_the_old_stderr_image(outdir, monkeypatch):
    """The second output fails to write: the first is written whole, the second keeps its old bytes."""
    import raylab.render
    from raylab.render import RenderResult

    def fake_render(*a, **k):
        z = np.zeros((2, 2, 3))
        return RenderResult(z + 0.5, z + np.nan, np.ones((2, 2), int), 0.1, 0.0, 4, 0, "pt-mis",
                            {"width": 2, "height": 2, "threads": 1}, np.zeros((2, 2), int), 0.1, 1)
    monkeypatch.setattr(raylab.render, "render", fake_render)
    (outdir / "se.png").write_bytes(b"old stderr")
    code, out, err = run_cli(["render", "cornell", "-o", outdir / "new.png", "--stderr-out", outdir / "se.png",
                              "-q"])
    assert code == 1 and "Traceback" not in err and "se.png" in err and "NaN" in err
    assert (outdir / "se.png").read_bytes() == b"old stderr"
    assert read_image(outdir / "new.png").shape == (2, 2, 3)
    assert sorted(p.name for p in outdir.iterdir()) == ["new.png", "old.png", "se.png"]
