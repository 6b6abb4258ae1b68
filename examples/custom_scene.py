"""Build a scene with the Python API, render it with two integrators and save both.

    python examples/custom_scene.py --out out/

A glass sphere and a rough metal sphere on a diffuse floor, lit by a spherical light and a dim
sky: the kind of scene where MIS matters.
"""
import argparse
import pathlib

import numpy as np

from raylab.image import write_image
from raylab.materials import params as mat
from raylab.render import render
from raylab.scene import Scene


def build(width=160, height=120):
    sc = Scene(name="two-spheres", width=width, height=height, max_depth=8)
    # the [-1,1]² rectangle (facing +z) turned to face +y, 8×8 wide, at y = -1
    floor = np.array([[4, 0, 0, 0], [0, 0, 4, -1], [0, -4, 0, 0], [0, 0, 0, 1]], float)
    sc.add_rectangle(to_world=floor, material=mat.diffuse((0.6, 0.6, 0.55)))
    sc.add_sphere((-0.6, -0.5, 0.0), 0.5, material=mat.dielectric(int_ior="bk7"))
    sc.add_sphere((0.6, -0.5, 0.0), 0.5, material=mat.roughconductor(0.15, specular_reflectance=(0.9, 0.6, 0.3)))
    sc.add_sphere((0.0, 1.5, 1.0), 0.2, material=mat.diffuse(0.0), emission=(40.0, 36.0, 30.0))
    sc.set_environment((0.05, 0.06, 0.08))
    sc.look_at(origin=(0.0, 0.3, 4.0), target=(0.0, -0.4, 0.0), fov=40.0)
    return sc.freeze()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out")
    ap.add_argument("--spp", type=int, default=64)
    args = ap.parse_args(argv)
    out = pathlib.Path(args.out)
    scene = build()
    for integ in ("pt-nee", "pt-mis"):
        res = render(scene, integrator=integ, spp=args.spp, seed=0, progress=False)
        write_image(out / f"two_spheres_{integ}.png", res.image)
        print(f"{integ}: {res.elapsed:.2f} s, mean σ/μ = {res.rel_error:.3f} -> {out}/two_spheres_{integ}.png")


if __name__ == "__main__":
    main()
