"""Ground truth for benchmarks: Mitsuba 3 references from ``shared/refs``, image files given on
the command line, or a long raylab render made and cached on request.

A reference always carries its own standard-error image (zero where unknown), so a noisy
reference is never mistaken for truth: ``relmse_floor`` says how much error it contributes.
"""
import hashlib
import json
import os
import pathlib
from dataclasses import dataclass, field

import numpy as np

from raylab.bench.metrics import block_mean, block_se, relmse_floor

# Built-in scenes that are the same scene as a Mitsuba file in shared/scenes.
BUILTIN_TO_SHARED = {"cornell": "cbox", "caustic": "caustic", "veach-mis": "veach_mis"}


@dataclass
class Reference:
    image: np.ndarray          # H×W×3 float64
    stderr: np.ndarray         # H×W×3 float64 (zeros when unknown)
    spp: float                 # samples per pixel behind it (inf for an analytic one, 0 when unknown)
    source: str
    meta: dict = field(default_factory=dict)

    @property
    def floor(self):
        """The relMSE this reference's own noise adds to any comparison."""
        return relmse_floor(self.image, self.stderr)

    def at_resolution(self, width, height):
        """The reference as seen by a box-filtered render at width × height (a k×k block mean)."""
        h, w = self.image.shape[:2]
        if (w, h) == (width, height):
            return self
        if w % width or h % height or w // width != h // height:
            raise ValueError(f"reference {self.source} is {w}x{h}; a {width}x{height} render is not an "
                             f"integer k×k block reduction of it")
        k = w // width
        return Reference(block_mean(self.image, k), block_se(self.stderr, k), self.spp * k * k,
                         f"{self.source} (block mean {k}x{k})", dict(self.meta))


def shared_dir():
    """The ``shared`` folder: $RAYLAB_SHARED, else ``../shared`` beside the project checkout."""
    env = os.environ.get("RAYLAB_SHARED")
    if env:
        return pathlib.Path(env)
    return pathlib.Path(__file__).resolve().parents[3] / "shared"


def load_reference_file(path, stderr_path=None):
    """Load a reference image (EXR, PFM or NPY) and, optionally, its standard-error image."""
    from raylab.image import read_image
    path = pathlib.Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"reference image not found: {path}")
    img = np.asarray(read_image(path), np.float64)
    se = np.zeros_like(img)
    if stderr_path is not None:
        se = np.asarray(read_image(stderr_path), np.float64)
        if se.shape != img.shape:
            raise ValueError(f"{stderr_path}: standard-error image shape {se.shape} != reference {img.shape}")
    return Reference(img, se, 0.0, str(path))


def find_shared_reference(scene):
    """The Mitsuba reference for a ``shared/scenes`` file or the built-in scene equal to it, or None.

    ``scene`` is a built-in name or a path to a Mitsuba XML file. Looks for
    ``refs/NAME_ref.npy`` beside the file's ``scenes`` folder, then in ``shared_dir()``.
    """
    scene = str(scene)
    if scene in BUILTIN_TO_SHARED:
        stem, roots = BUILTIN_TO_SHARED[scene], [shared_dir()]
    else:
        p = pathlib.Path(scene)
        stem, roots = p.stem, [p.resolve().parent.parent, shared_dir()]
    for root in roots:
        ref = root / "refs" / f"{stem}_ref.npy"
        if ref.is_file():
            se = root / "refs" / f"{stem}_ref_se.npy"
            meta_path = root / "refs" / f"{stem}_ref.json"
            meta = json.loads(meta_path.read_text()) if meta_path.is_file() else {}
            img = np.load(ref).astype(np.float64)
            stderr = np.load(se).astype(np.float64) if se.is_file() else np.zeros_like(img)
            return Reference(img, stderr, float(meta.get("total_spp", 0)), str(ref), meta)
    return None


def _cache_dir():
    return pathlib.Path(os.environ.get("RAYLAB_CACHE", pathlib.Path.home() / ".cache" / "raylab")) / "references"


def scene_fingerprint(name):
    """Bytes that change whenever built-in scene ``name`` does (its frozen arrays and settings), so
    a cached reference of an older version of the scene is never reused."""
    from raylab.scene import load
    frozen = load(name)
    h = hashlib.sha256(name.encode())
    for field in frozen.arrays._fields:
        a = getattr(frozen.arrays, field)
        if isinstance(a, np.ndarray):
            h.update(field.encode() + np.ascontiguousarray(a).tobytes())
    h.update(repr(sorted((k, repr(v)) for k, v in frozen.settings.items())).encode())
    cam = frozen.camera
    h.update(repr(tuple(np.asarray(getattr(cam, f)).tobytes() if isinstance(getattr(cam, f), np.ndarray)
                        else getattr(cam, f) for f in cam._fields)).encode())
    return h.digest()


def make_reference(scene, width=None, height=None, integrator="pt-mis", spp=None, time=None, seed=1_000_003,
                   cache=True, progress=True, cached_only=False):
    """Render (or load from the cache) a long raylab render to serve as a reference.

    The key covers the scene file's contents, resolution, integrator, budget and seed, so a changed
    scene is never compared with a stale reference. The render's own standard error is stored.
    ``cached_only``: return None instead of rendering when the cache does not hold it.
    """
    from raylab.render import render
    from raylab.scene import load
    if spp is None and time is None:
        spp = 4096
    src = pathlib.Path(str(scene))
    content = src.read_bytes() if src.is_file() else scene_fingerprint(str(scene))
    key = hashlib.sha256(content + repr((str(scene), width, height, integrator, spp, time, seed)).encode()).hexdigest()[:16]
    path = _cache_dir() / f"{src.stem if src.is_file() else scene}-{key}.npz"
    if cache and path.is_file():
        z = np.load(path, allow_pickle=False)
        return Reference(z["image"], z["stderr"], float(z["spp"]), f"{path} (cached raylab {integrator})")
    if cached_only:
        return None
    frozen = load(str(scene))
    res = render(frozen, integrator=integrator, spp=spp, time=time, seed=seed, width=width, height=height,
                 progress=progress)
    mean_spp = float(np.mean(res.spp))
    if cache:
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, image=res.image, stderr=res.stderr, spp=mean_spp)
    return Reference(np.asarray(res.image, np.float64), np.asarray(res.stderr, np.float64), mean_spp,
                     f"raylab {integrator} {mean_spp:.0f} spp" + (f" (cached at {path})" if cache else ""))
