"""Run scenes × integrators × budgets × seeds and measure error against time.

Every point records wall time with compilation separated out (each integrator is compiled by a
tiny warm-up render first), samples, rays traced, and the error against a reference: RMSE, relMSE, the render's
own mean standard error and the ratio of squared error to predicted variance (``mse_over_var``) that
tells variance from bias.
"""
import math
import os
import pathlib
import time as _time
from dataclasses import dataclass, field

import numpy as np

from raylab.bench import metrics
from raylab.bench.references import Reference, find_shared_reference, load_reference_file, make_reference

SUITES = {
    # A few minutes on 2 cores: the README figure and the CI smoke test use this.
    "default": dict(scenes=["cornell", "veach-mis"], integrators="pixel", spp=[4, 16, 64], times=None,
                    seeds=[0], scale=2),
    # Lecture §12: path tracing against light tracing, PT + LT and BDPT at equal time (≈ 2 min).
    "light-transport": dict(scenes=["cornell", "veach-mis", "caustic"], integrators=["pt-mis", "lt", "pt-lt", "bdpt"],
                            spp=None, times=[1.0, 4.0], seeds=[0, 1], scale=1),
    # Lecture §14–15: the photon methods against path tracing and BDPT at equal time (≈ 3 min).
    "photons": dict(scenes=["cornell", "caustic"], integrators=["pt-mis", "bdpt", "pm", "ppm", "sppm", "pt-ppm"],
                    spp=None, times=[1.0, 4.0], seeds=[0, 1], scale=1),
    # Lecture §16: the irradiance-cache methods against path tracing and SPPM at equal time, 20 s
    # the budget (≈ 6 min; cornell-glossy needs --make-reference the first time).
    "irradiance": dict(scenes=["cornell", "cornell-glossy", "caustic"],
                       integrators=["pt-mis", "sppm", "ic", "ic-fg", "pm-fg-ic-ppm"], spp=None, times=[1.0, 4.0, 20.0],
                       seeds=[0], scale=1),
    # Lecture §13: Metropolis light transport and ERPT against path tracing and BDPT at equal time, on the
    # Mitsuba scenes and on the room lit through a slit (``gap``), whose reference is a long BDPT render
    # made once by benchmarks/make_gap_reference.py (``ref_*``; cached; 15 min) (≈ 9 min on 2 cores).
    "mlt": dict(scenes=["cornell", "veach-mis", "caustic", "gap"],
                integrators=["pt-mis", "bdpt", "pssmlt", "pssmlt-bdpt", "erpt"],
                spp=None, times=[2.0, 8.0], seeds=[0, 1], scale=4, make_ref=True, ref_integrator="bdpt",
                ref_time=900.0),
    # Path tracing alone: the four estimators of Lecture §8–11 at equal time on the Mitsuba scenes (≈ 1 min).
    "pt": dict(scenes=["cornell", "veach-mis", "caustic"], integrators=["pt-uniform", "pt-cosine", "pt-nee", "pt-mis"],
               spp=None, times=[1.0, 4.0], seeds=[0], scale=2),
    # Caustics seen directly, in a mirror (SDS) and through glass: the methods built for them (≈ 4 min).
    "caustics": dict(scenes=["caustic", "caustic-mirror", "cornell-glass"],
                     integrators=["pt-mis", "bdpt", "pssmlt", "ppm", "sppm", "pt-ppm", "pm-fg-ic-ppm"],
                     spp=None, times=[1.0, 4.0], seeds=[0], scale=4,
                     refs={"caustic-mirror": dict(integrator="pt-mis", time=600.0),
                           "cornell-glass": dict(integrator="pt-mis", time=300.0)}),
    # Lecture §18: every radiance method on one scene per light-transport effect, at two equal-time
    # budgets, scored on the lecture's functionality / speed / simplicity scales
    # (raylab.bench.lecture18; ≈ 35 min, up to an hour with the references made the first time).
    "lecture18": dict(scenes=["cornell", "veach-mis", "caustic", "caustic-mirror", "gap", "cornell-point"],
                      integrators="radiance", spp=None, times=[2.0, 8.0], seeds=[0], scale=4,
                      refs={"caustic-mirror": dict(integrator="pt-mis", time=600.0),
                            "cornell-point": dict(integrator="pt-mis", time=300.0),
                            "gap": dict(integrator="bdpt", time=900.0, full=True)},
                      report="lecture18"),
    # The full figures: finer budgets, several seeds, full resolution.
    "full": dict(scenes=["cornell", "veach-mis", "caustic"], integrators=None, spp=None,
                 times=[1.0, 2.0, 4.0, 8.0, 16.0], seeds=[0, 1, 2], scale=1),
    # CI: checks the harness end to end in seconds.
    "smoke": dict(scenes=["cornell"], integrators=["pt-mis"], spp=[1, 4], times=None, seeds=[0], scale=8),
}


@dataclass
class BenchResult:
    points: list = field(default_factory=list)       # one dict per (scene, integrator, budget, seed)
    images: dict = field(default_factory=dict)       # (scene, integrator, budget) -> image of seed 0
    references: dict = field(default_factory=dict)   # scene -> Reference (at the benchmark resolution)
    peers: list = field(default_factory=list)        # rows from optional peers (Mitsuba)

    def table(self):
        """Points aggregated over seeds: mean and spread of every metric."""
        groups = {}
        for p in self.points:
            groups.setdefault((p["scene"], p["integrator"], p["budget_kind"], p["budget"]), []).append(p)
        rows = []
        for (scene, integ, kind, budget), ps in groups.items():
            row = dict(scene=scene, integrator=integ, budget_kind=kind, budget=budget, seeds=len(ps))
            for key in ("time", "spp", "relmse", "rmse", "mean_rel_se", "mse_over_var", "compile_time", "samples_per_s", "rays_per_s"):
                vals = np.array([p[key] for p in ps], np.float64)
                row[key] = float(np.mean(vals))
                row[key + "_std"] = float(np.std(vals, ddof=1)) if len(vals) > 1 else 0.0
            row["efficiency"] = metrics.efficiency(row["relmse"], row["time"])
            if all("records" in p for p in ps):
                row["records"] = float(np.mean([p["records"] for p in ps]))
            rows.append(row)
        return rows


def radiance_integrators():
    """Every registered integrator that renders radiance: all but the AOVs (normals, albedo, ...)."""
    from raylab.integrators import registry
    from raylab.bench.lecture18 import _defining_module
    return [n for n in registry.names() if not _defining_module(registry.get(n).make_params).endswith(".aov")]


def suite_seconds(suite, n_integrators):
    """The rendering seconds a time-budgeted suite spends (compiling and references not included)."""
    return len(suite["scenes"]) * n_integrators * sum(suite.get("times") or ()) * len(suite["seeds"])


def default_unbiased_integrators(kind=None):
    """Every registered integrator that is unbiased and renders radiance (not an AOV), of one
    ``kind`` ("pixel", "iterative") or all."""
    from raylab.integrators import registry
    return registry.names(unbiased=True, kind=kind)


def resolve_reference(scene, frozen, width, height, reference=None, reference_se=None,
                      make_ref=False, ref_spp=None, ref_time=None, progress=True, ref_integrator="pt-mis",
                      spec=None):
    """The reference for ``scene`` at the benchmark resolution, or None when there is none.

    ``reference``: a file (or a :class:`Reference`); else the ``shared/refs`` one; else, with
    ``make_ref``, a long render, cached: ``spec`` (a suite's per-scene ``refs`` entry: integrator,
    time, ``full``) or ``ref_integrator`` for ``ref_spp`` / ``ref_time`` at the scene's resolution.
    A ``spec`` without ``full`` renders at the benchmark resolution: the same noise for a fraction
    of the time, since a reference's error per pixel depends on its samples per pixel only."""
    if isinstance(reference, Reference):
        ref = reference
    elif reference is not None:
        ref = load_reference_file(reference, reference_se)
    else:
        ref = find_shared_reference(scene)
        if ref is None and make_ref and spec is not None:
            full = spec.get("full", False)
            ref = make_reference(scene, width=frozen.settings["width"] if full else width,
                                 height=frozen.settings["height"] if full else height,
                                 integrator=spec["integrator"], time=spec["time"], progress=progress)
        elif ref is None and make_ref:
            ref = make_reference(scene, width=frozen.settings["width"], height=frozen.settings["height"],
                                 integrator=ref_integrator, spp=ref_spp, time=ref_time, progress=progress)
    if ref is None:
        return None
    return ref.at_resolution(width, height)


def run_bench(scenes, integrators=None, spp=None, times=None, seeds=(0,), scale=1, width=None, height=None,
              reference=None, reference_se=None, make_ref=False, ref_spp=None, ref_time=None,
              sampler="independent", threads=None, mitsuba=False, progress=False, log=print, ref_integrator="pt-mis",
              refs=None, bar=None, dask=None, **render_opts):
    """Benchmark every integrator on every scene at every budget.

    Parameters
    ----------
    scenes : list of built-in names or Mitsuba XML paths.
    integrators : names from the registry (default: every unbiased one; "pixel" or "iterative":
        every unbiased one of that kind).
    spp, times : budgets, samples per pixel and/or seconds per render.
    scale : render at (W/scale, H/scale) of the scene's film, compared with the reference's
        scale×scale block mean (exact for the box filter).
    reference, reference_se : an image file (and its standard error) to use instead of the
        automatic ``shared/refs`` lookup; ``make_ref`` renders and caches one when none is found
        (with ``ref_integrator``, or per scene as ``refs[scene]`` says: see :func:`resolve_reference`).
    bar : a ``tqdm`` bar over the suite's rendering seconds, advanced by each render's budget.
    dask : a Dask scheduler address or ``distributed.Client``: every (scene, integrator, budget,
        seed) point becomes a task (:mod:`raylab.cluster`); references are resolved here first.
    mitsuba : also run Mitsuba 3's ``path`` integrator (when installed) at the same spp.
    **render_opts : passed to every ``raylab.render`` call (e.g. ``max_depth``).
    """
    from raylab.render import render
    from raylab.scene import load
    if not spp and not times:
        raise ValueError("give at least one budget: spp and/or times")
    budgets = [("spp", int(n)) for n in (spp or [])] + [("time", float(t)) for t in (times or [])]
    if integrators in ("pixel", "iterative"):
        integrators = default_unbiased_integrators(integrators)
    elif integrators == "radiance":
        integrators = radiance_integrators()
    integrators = list(integrators or default_unbiased_integrators())
    result = BenchResult()
    plan = []       # (scene, frozen, w, h, ref, integrator, budget kind, budget, seed), in report order
    for scene in scenes:
        frozen = load(str(scene))
        w = width or frozen.settings["width"] // scale
        h = height or frozen.settings["height"] // scale
        ref = resolve_reference(scene, frozen, w, h, reference, reference_se, make_ref, ref_spp, ref_time, progress,
                                ref_integrator, (refs or {}).get(str(scene)))
        result.references[str(scene)] = ref
        if ref is None:
            log(f"[bench] {scene}: no reference (give --reference or --make-reference); errors are NaN")
        plan += [(str(scene), frozen, w, h, ref, integ, kind, budget, seed)
                 for integ in integrators for kind, budget in budgets for seed in seeds]

    warm_times = {}

    def measure(scene, frozen, w, h, integ, kind, budget, seed):
        if (scene, integ) not in warm_times:   # the compile probe, kept out of the timed render
            t0 = _time.perf_counter()
            warm = render(frozen, integrator=integ, spp=1, width=8, height=8, seed=0, threads=threads,
                          sampler=sampler, progress=False, **render_opts)
            warm_times[(scene, integ)] = max(warm.compile_time,
                                             _time.perf_counter() - t0 - warm.elapsed + warm.compile_time)
        kw = dict(spp=budget) if kind == "spp" else dict(time=budget)
        res = render(frozen, integrator=integ, width=w, height=h, seed=int(seed), threads=threads,
                     sampler=sampler, progress=progress, **kw, **render_opts)
        return res, warm_times[(scene, integ)]

    if dask is not None:    # every point a task (raylab.cluster); the results come back in plan order
        from raylab import cluster
        client, owned = cluster._client(dask)
        try:
            results = cluster.run_points(client, [(sc, integ, kind, budget, seed, w, h, threads, sampler, render_opts)
                                                   for sc, _, w, h, _, integ, kind, budget, seed in plan])
        finally:
            if owned:
                client.close()
    else:
        results = (measure(sc, fr, w, h, integ, kind, budget, seed) for sc, fr, w, h, _, integ, kind, budget, seed in plan)
    for (scene, _, _, _, ref, integ, kind, budget, seed), (res, compile_time) in zip(plan, results):
        p = _point(scene, integ, kind, budget, int(seed), res, ref, compile_time)
        result.points.append(p)
        if bar is not None:
            bar.set_postfix_str(f"{pathlib.Path(scene).stem} {integ}", refresh=False)
            bar.update(budget if kind == "time" else 0)
        if seed == seeds[0]:
            result.images[(scene, integ, f"{kind}={budget:g}")] = np.asarray(res.image)
        acc = "".join(f" {k}={v:.3f}" for k, v in p.items() if k.startswith("acceptance"))
        log(f"[bench] {scene:>10} {integ:>10} {kind}={budget:<6g} seed={seed} "
            f"t={p['time']:.3f}s spp={p['spp']:.1f} relMSE={p['relmse']:.3e} mse/var={p['mse_over_var']:.2f}"
            f"{acc}")
    if mitsuba:
        for scene in scenes:
            sc, _, w, h, ref = next(item[:5] for item in plan if item[0] == str(scene))
            result.peers.extend(run_mitsuba_peer(scene, w, h, [b for k, b in budgets if k == "spp"], seeds, ref, log))
    return result


def _point(scene, integ, kind, budget, seed, res, ref, compile_time):
    img = np.asarray(res.image, np.float64)
    se = np.asarray(res.stderr, np.float64)
    spp_mean = float(np.mean(res.spp))
    p = dict(scene=scene, integrator=integ, budget_kind=kind, budget=budget, seed=seed,
             time=float(res.elapsed), compile_time=float(compile_time), spp=spp_mean,
             samples=int(res.samples), samples_per_s=float(res.samples) / max(float(res.elapsed), 1e-12),
             rays=int(res.rays), rays_per_s=float(res.rays) / max(float(res.elapsed), 1e-12),
             bad_samples=int(res.bad_samples), mean_rel_se=metrics.mean_rel_se(img, se),
             rmse=math.nan, relmse=math.nan, mse_over_var=math.nan, expected_relmse=math.nan, ref_floor=math.nan)
    if res.extras and "records" in res.extras:          # the irradiance cache's size
        p["records"] = int(res.extras["records"])
    for k, v in (getattr(res, "extras", None) or {}).items():
        if k.startswith("acceptance"):        # Metropolis methods: acceptance rates per mutation kind
            p[k] = float(v)
    if ref is not None:
        p.update(rmse=metrics.rmse(img, ref.image), relmse=metrics.relmse(img, ref.image),
                 mse_over_var=metrics.mse_over_variance(img, se, ref.image, ref.stderr), ref_floor=ref.floor)
        if ref.spp > 0:
            p["expected_relmse"] = metrics.expected_relmse(ref.image, ref.stderr, ref.spp, spp_mean)
    return p


LLVM_GLOBS = ("/usr/lib/x86_64-linux-gnu/libLLVM.so.19*", "/usr/lib/aarch64-linux-gnu/libLLVM.so.19*",
              "/usr/lib/llvm-19/lib/libLLVM.so.19*")
"""Where Debian's ``libllvm19`` puts the library Mitsuba 3.9's ``llvm_ad_rgb`` works with."""


def mitsuba_variant(log=print):
    """The Mitsuba 3 variant the peer comparison runs: ``$RAYLAB_MITSUBA_VARIANT`` when set, else
    ``llvm_ad_rgb`` (Mitsuba's fastest CPU mode) when an LLVM 19 library is found
    (``$DRJIT_LIBLLVM_PATH``, or :data:`LLVM_GLOBS`) and a child process can load a scene with it,
    else ``scalar_rgb``. The probe runs in a child because a mismatched LLVM takes the whole
    process down instead of raising. Sets ``DRJIT_LIBLLVM_PATH`` for this process when it
    chooses llvm, and logs the choice."""
    if _VARIANT:
        return _VARIANT[0]
    _VARIANT.append(_choose_mitsuba_variant(log))
    return _VARIANT[0]


_VARIANT = []   # mitsuba_variant's choice, made once per process


def _choose_mitsuba_variant(log):
    chosen = os.environ.get("RAYLAB_MITSUBA_VARIANT")
    if chosen:
        log(f"[bench] mitsuba variant {chosen} ($RAYLAB_MITSUBA_VARIANT)")
        return chosen
    import glob
    import subprocess
    import sys
    lib = os.environ.get("DRJIT_LIBLLVM_PATH") or next(
        (p for g in LLVM_GLOBS for p in sorted(glob.glob(g))), None)
    if lib:
        probe = ("import mitsuba as mi; mi.set_variant('llvm_ad_rgb'); "
                 "mi.render(mi.load_dict(mi.cornell_box()), spp=1)")
        env = dict(os.environ, DRJIT_LIBLLVM_PATH=lib)
        try:
            ok = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True,
                                timeout=300).returncode == 0
        except (OSError, subprocess.TimeoutExpired):
            ok = False
        if ok:
            os.environ["DRJIT_LIBLLVM_PATH"] = lib
            log(f"[bench] mitsuba variant llvm_ad_rgb (LLVM: {lib})")
            return "llvm_ad_rgb"
        log(f"[bench] mitsuba llvm_ad_rgb does not start with {lib}; using scalar_rgb")
    else:
        log("[bench] mitsuba variant scalar_rgb (no LLVM 19 library found for llvm_ad_rgb: "
            "apt-get install libllvm19)")
    return "scalar_rgb"


def run_mitsuba_peer(scene, width, height, spp_list, seeds, ref, log=print):
    """Mitsuba 3's ``path`` on the same XML file at the same spp, when the package is installed.

    Returns rows with time, samples/s and relMSE; an empty list when Mitsuba is absent or the
    scene is a built-in (Mitsuba needs the XML file)."""
    try:
        import mitsuba as mi
    except ImportError:
        log("[bench] mitsuba not installed: peer comparison skipped (pip install mitsuba)")
        return []
    import pathlib
    from raylab.bench.references import BUILTIN_TO_SHARED, shared_dir
    path = pathlib.Path(str(scene))
    if not path.is_file():
        stem = BUILTIN_TO_SHARED.get(str(scene))
        path = shared_dir() / "scenes" / f"{stem}.xml" if stem else path
        if not path.is_file():
            log(f"[bench] mitsuba peer: no XML file for {scene}")
            return []
    variant = mitsuba_variant(log)
    if variant not in mi.variants():
        log(f"[bench] mitsuba: variant {variant} is not available ({', '.join(mi.variants())})")
        return []
    try:
        mi.set_variant(variant)
        sc = mi.load_file(str(path))
    except Exception as exc:  # an unusable optional peer is reported, never fatal
        log(f"[bench] mitsuba {variant}: could not load {path}: {exc}")
        return []
    rows = []
    for spp in spp_list:
        for seed in seeds:
            mi.render(sc, spp=1, seed=int(seed))  # JIT / warm-up, not timed
            t0 = _time.perf_counter()
            img = np.array(mi.render(sc, spp=int(spp), seed=int(seed)))[..., :3].astype(np.float64)
            dt = _time.perf_counter() - t0
            k = img.shape[1] // width
            if k > 1 and img.shape[1] == k * width and img.shape[0] == k * height:
                img = metrics.block_mean(img, k)   # Mitsuba renders the film's size; compare like for like
            row = dict(scene=str(scene), peer=f"mitsuba {variant}", spp=spp, seed=seed, time=dt,
                       samples_per_s=img.shape[0] * img.shape[1] * k * k * spp / dt, relmse=math.nan)
            if ref is not None and img.shape == ref.image.shape:
                row["relmse"] = metrics.relmse(img, ref.image)
            rows.append(row)
            log(f"[bench] {scene:>10} mitsuba:{variant} spp={spp} t={dt:.3f}s relMSE={row['relmse']:.3e}")
    return rows
