"""Renders and benchmarks split into tasks on a Dask ``distributed.LocalCluster`` (raylab.cluster).

A split render must equal the local render of the same samples to float64 rounding, be
bit-identical between runs with the same split, and lose or double-count nothing when a worker
dies mid-task.
"""
import os
import signal
import threading
import time

import numpy as np
import pytest
from distributed import Client, LocalCluster

from raylab import cluster
from raylab.cli import main as cli_main
from raylab.image import read_image
from raylab.render import render

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def client():
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as lc, \
            Client(lc) as c:
        yield c


def test_split_covers_the_range_evenly():
    assert cluster.split(10, 3) == [(0, 3), (3, 3), (6, 4)]
    assert cluster.split(2, 5) == [(0, 1), (1, 1)]
    with pytest.raises(ValueError):
        cluster.split(0, 2)


@pytest.mark.parametrize("integrator", ["pt-mis", "bdpt"])
def test_sample_ranges_equal_the_local_render(client, integrator):
    kw = dict(width=24, height=24, seed=5)
    local = render("cornell", integrator=integrator, spp=6, progress=False, **kw)
    a = cluster.render("cornell", integrator, spp=6, dask=client, tasks=3, **kw)
    b = cluster.render("cornell", integrator, spp=6, dask=client, tasks=3, **kw)
    assert a.mode == "samples" and a.tasks == 3
    assert np.array_equal(a.image, b.image) and np.array_equal(a.stderr, b.stderr)   # same split: bit-identical
    np.testing.assert_allclose(a.image, local.image, rtol=1e-12, atol=1e-14)
    # the variance is a difference of sums: equal to rounding relative to the mean², not to itself
    # (a pixel whose samples are all equal has σ² = 0 in one order and ~1e-16·mean² in another)
    dvar = np.abs(a.stderr ** 2 - local.stderr ** 2)
    assert np.all(dvar <= 1e-9 * local.stderr ** 2 + 1e-12 * local.image ** 2 + 1e-300), dvar.max()
    assert a.samples == local.samples
    other = cluster.render("cornell", integrator, spp=2, dask=client, tasks=3, width=8, height=8, seed=5)
    assert other.image.shape == (8, 8, 3)      # a new call, not the stored result of the same ranges
    if a.spp is not None and integrator == "pt-mis":
        assert (a.spp == 6).all()


def test_stateful_methods_split_into_independent_runs(client):
    kw = dict(width=16, height=16)
    res = cluster.render("cornell", "sppm", spp=4, seed=2, dask=client, tasks=2, **kw)
    assert res.mode == "runs" and res.tasks == 2
    runs = [render("cornell", integrator="sppm", spp=2, seed=2 + k * cluster.RUN_SEED_STRIDE, progress=False, **kw)
            for k in range(2)]
    np.testing.assert_allclose(res.image, 0.5 * (runs[0].image + runs[1].image), rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(res.stderr, 0.5 * np.hypot(runs[0].stderr, runs[1].stderr), rtol=1e-12, atol=1e-14)


def test_a_worker_killed_mid_task_is_retried_without_loss(client):
    kw = dict(width=96, height=96, seed=11)
    cluster.render("cornell", "pt-mis", spp=2, dask=client, tasks=2, width=8, height=8)   # warm both workers
    out, killed = {}, []

    def run():
        out["res"] = cluster.render("cornell", "pt-mis", spp=48, dask=client, tasks=4, retries=0, **kw)

    th = threading.Thread(target=run)
    th.start()
    deadline = time.time() + 120
    while not killed and time.time() < deadline and th.is_alive():
        for addr, keys in client.processing().items():
            if any(str(k).startswith("raylab-render") for k in keys):
                pid = client.run(os.getpid, workers=[addr])[addr]
                os.kill(pid, signal.SIGKILL)
                killed.append(addr)
                break
        time.sleep(0.01)
    th.join(300)
    assert killed, "no task was seen running: nothing was killed"
    local = render("cornell", integrator="pt-mis", spp=48, progress=False, **kw)
    np.testing.assert_allclose(out["res"].image, local.image, rtol=1e-12, atol=1e-14)
    assert out["res"].samples == local.samples          # no range lost, none counted twice


def test_cli_render_and_bench_on_dask(client, tmp_path, capsys):
    addr = client.scheduler.address
    npy = tmp_path / "c.npy"
    assert cli_main(["render", "cornell", "-o", str(npy), "--spp", "4", "--width", "16", "--height", "16",
                     "--dask", addr, "--dask-tasks", "2", "--quiet"]) == 0
    local = render("cornell", spp=4, width=16, height=16, progress=False)
    np.testing.assert_allclose(read_image(npy), local.image, rtol=1e-6, atol=1e-12)   # stored as float32
    assert cli_main(["render", "cornell", "-o", str(npy), "--time", "1", "--dask", addr]) != 0
    assert "give --spp" in capsys.readouterr().err

    from raylab.bench.suite import run_bench
    opts = dict(scenes=["cornell"], integrators=["pt-mis"], spp=[2], scale=16, log=lambda *a: None)
    on_dask, here = run_bench(dask=client, **opts), run_bench(**opts)
    key = ("cornell", "pt-mis", "spp=2")
    assert np.array_equal(on_dask.images[key], here.images[key])
    assert on_dask.points[0]["relmse"] == here.points[0]["relmse"]
