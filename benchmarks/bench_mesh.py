"""Path tracing on a 1.31 M-triangle mesh: samples per second of raylab's ``pt-mis`` against
Mitsuba 3's ``path`` on the same XML file (issue 17's large-scene target).

Usage::

    python benchmarks/bench_mesh.py                     # 512², 16 spp, subdivisions 8 (1,310,720 triangles)
    python benchmarks/bench_mesh.py --spp 32 --subdivisions 7 --markdown figures/bench_mesh.md

The scene is written to a temporary folder as Mitsuba 3 XML with a binary PLY: an icosphere of
``20·4^subdivisions`` flat-shaded diffuse triangles on a diffuse ground, lit by one rectangular
area light, seen by a 512² camera (box filter, independent sampler, Mitsuba's ``path``
settings: unlimited depth, Russian roulette from depth 5). Both renderers load the same file.

What it measures, in one run, each renderer warmed up first (compiles and scene loads are
reported but not counted in samples per second):

* scene load (parse, mesh, BVH build) of each;
* samples per second of raylab ``pt-mis`` on 2 threads and on 1 (the thread scaling), on 2
  threads with its rays traced in streams (``wavefront=True``, ``raylab.integrators._pathwave``),
  and of
  Mitsuba's ``path`` in the variant :func:`raylab.bench.suite.mitsuba_variant` picks (``llvm_ad_rgb``
  when LLVM 19 is installed), at the same spp;
* as a check that the two scenes are the same: the mean of each image, with raylab's standard
  error from its own standard-error image; the two should agree within a few σ.
"""
import argparse
import math
import pathlib
import sys
import tempfile
import time

import numpy as np

SCENE_XML = """<?xml version="1.0" encoding="utf-8"?>
<scene version="3.0.0">
  <integrator type="path"><integer name="max_depth" value="-1"/><integer name="rr_depth" value="5"/></integrator>
  <sensor type="perspective">
    <float name="fov" value="40"/>
    <transform name="to_world"><lookat origin="0, 2.2, 4.5" target="0, 0.9, 0" up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="16"/></sampler>
    <film type="hdrfilm"><integer name="width" value="{size}"/><integer name="height" value="{size}"/>
      <rfilter type="box"/><string name="pixel_format" value="rgb"/></film>
  </sensor>
  <shape type="ply">
    <string name="filename" value="mesh.ply"/>
    <boolean name="face_normals" value="true"/>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.7, 0.5, 0.3"/></bsdf>
  </shape>
  <shape type="rectangle">
    <transform name="to_world"><scale x="6" y="6" z="1"/><rotate x="1" y="0" z="0" angle="-90"/></transform>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.6, 0.6, 0.6"/></bsdf>
  </shape>
  <shape type="rectangle">
    <transform name="to_world"><scale x="0.8" y="0.8" z="1"/><rotate x="1" y="0" z="0" angle="90"/>
      <translate x="0.8" y="3.5" z="0.8"/></transform>
    <bsdf type="diffuse"><rgb name="reflectance" value="0, 0, 0"/></bsdf>
    <emitter type="area"><rgb name="radiance" value="12, 12, 12"/></emitter>
  </shape>
</scene>
"""


def write_scene(folder, subdivisions, size):
    """``folder/mesh.xml`` and its ``mesh.ply`` (an icosphere of radius 0.9 resting on the ground)."""
    import trimesh
    ico = trimesh.creation.icosphere(subdivisions=subdivisions, radius=0.9)
    ico.apply_translation([0.0, 0.9, 0.0])
    folder = pathlib.Path(folder)
    (folder / "mesh.ply").write_bytes(trimesh.exchange.ply.export_ply(ico, encoding="binary", include_attributes=False))
    (folder / "mesh.xml").write_text(SCENE_XML.format(size=size))
    return folder / "mesh.xml", len(ico.faces)


def _image_mean(img, se=None):
    """Mean of the image over pixels and channels, and its standard error (from ``se`` if given)."""
    m = float(np.mean(img))
    err = float(math.sqrt(np.sum(np.asarray(se, np.float64) ** 2)) / se.size) if se is not None else math.nan
    return m, err


def run_raylab(xml, spp, threads, wavefront=False):
    from raylab.render import render
    t0 = time.perf_counter()
    render(str(xml), "pt-mis", spp=1, threads=threads, progress=False, wavefront=wavefront)   # compile or cache load
    first = time.perf_counter() - t0
    r = render(str(xml), "pt-mis", spp=spp, threads=threads, progress=False, seed=1, wavefront=wavefront)
    load = time.perf_counter() - t0 - first - r.elapsed - r.compile_time
    return dict(samples_per_s=r.samples / r.elapsed, time=r.elapsed, rays_per_sample=r.rays / r.samples,
                load=load, first=first, image=r.image, stderr=r.stderr)


def run_mitsuba(xml, size, spp):
    """Mitsuba's row from :func:`raylab.bench.suite.run_mitsuba_peer` (its warm-up render is not
    timed), with its scene load timed here; None when Mitsuba is not installed."""
    from raylab.bench import suite
    try:
        import mitsuba as mi
    except ImportError:
        print("mitsuba not installed: its column is left empty (pip install mitsuba)")
        return None
    variant = suite.mitsuba_variant()
    mi.set_variant(variant)
    t0 = time.perf_counter()
    sc = mi.load_file(str(xml))
    load = time.perf_counter() - t0
    rows = suite.run_mitsuba_peer(str(xml), size, size, [spp], [1], None, log=lambda *_: None)
    if not rows:
        return None
    img = np.array(mi.render(sc, spp=spp, seed=2))[..., :3].astype(np.float64)
    return dict(rows[0], variant=variant, load=load, image=img)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--subdivisions", type=int, default=8, help="icosphere subdivisions (8: 1,310,720 triangles)")
    ap.add_argument("--size", type=int, default=512, help="film width and height")
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--no-mitsuba", action="store_true", help="raylab only")
    ap.add_argument("--markdown", help="also write the table to this file")
    args = ap.parse_args(argv)
    import platform
    cpu = next((ln.split(":", 1)[1].strip() for ln in open("/proc/cpuinfo") if ln.startswith("model name")),
               platform.processor()) if pathlib.Path("/proc/cpuinfo").exists() else platform.processor()
    with tempfile.TemporaryDirectory(prefix="raylab-mesh-") as tmp:
        xml, n_tri = write_scene(tmp, args.subdivisions, args.size)
        two = run_raylab(xml, args.spp, 2)
        one = run_raylab(xml, args.spp, 1)
        wave = run_raylab(xml, args.spp, 2, wavefront=True)
        mi_row = None if args.no_mitsuba else run_mitsuba(xml, args.size, args.spp)
    lines = [f"{n_tri:,} triangles, {args.size}², {args.spp} spp, {cpu}; one run, each renderer warmed up first", "",
             "| renderer | scene load [s] | render [s] | M samples/s | relative to Mitsuba | image mean |",
             "|---|---:|---:|---:|---:|---:|"]
    ref_rate = mi_row["samples_per_s"] if mi_row else math.nan
    m2, e2 = _image_mean(two["image"], two["stderr"])
    rows = (("raylab pt-mis, 2 threads", two), ("raylab pt-mis, 1 thread", one),
            ("raylab pt-mis, 2 threads, rays in streams (`wavefront=True`)", wave))
    for name, row in rows:
        m, e = _image_mean(row["image"], row["stderr"])
        lines.append(f"| {name} | {row['load']:.2f} | {row['time']:.2f} | {row['samples_per_s'] / 1e6:.3f} | "
                     f"{row['samples_per_s'] / ref_rate:.2f} | {m:.4f} ± {e:.4f} |")
    if mi_row:
        mm, _ = _image_mean(mi_row["image"])
        lines.append(f"| Mitsuba 3 `path`, {mi_row['variant']} | {mi_row['load']:.2f} | {mi_row['time']:.2f} | "
                     f"{ref_rate / 1e6:.3f} | 1 | {mm:.4f} |")
    lines += ["", f"thread scaling 1 → 2: {two['samples_per_s'] / one['samples_per_s']:.2f}×; streamed / one path "
              f"at a time: {wave['samples_per_s'] / two['samples_per_s']:.2f}× (the same image: "
              f"{'yes' if np.array_equal(two['image'], wave['image']) else 'NO'}); "
              f"raylab traces {two['rays_per_sample']:.2f} rays per sample"]
    if mi_row:
        # Same estimator, same spp: Mitsuba's image mean has raylab's standard error, so the
        # difference has √2 times it.
        lines.append(f"image means differ by {(m2 - mm) / (math.sqrt(2) * e2):+.1f} σ (Mitsuba's σ taken equal to raylab's)")
    text = "\n".join(lines)
    print(text)
    if args.markdown:
        pathlib.Path(args.markdown).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
