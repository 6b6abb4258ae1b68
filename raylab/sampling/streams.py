"""Which random numbers a light-transport method draws: streams and dimensions (lecture §7, §12).

Every random number is ``sample_1d(smp, stream, index, dim)`` (``raylab.sampling.sampler``), a
pure function of (seed, stream, index, dim). The conventions below keep the numbers of camera
samples, light sub-paths and (later) photons and Markov chains apart, so that two methods never
reuse each other's numbers by accident and a method's image depends on the seed alone.

Streams
-------
* ``0 <= stream < W·H``: the pixel ``y·W + x`` — its camera samples, and in BDPT the light
  sub-path traced together with each camera sample (``index`` = the sample / iteration);
* ``LIGHT_STREAM0 + k``: light path ``k`` of an iteration of a method whose light paths belong
  to no pixel (light tracing), with ``index`` = the iteration;
* ``PHOTON_STREAM0 + k``: photon path ``k`` of a photon pass (photon maps, PPM), with ``index``
  = the pass, so a method that traces both light paths and photons never reuses numbers;
* ``IRRADIANCE_STREAM0 + pixel``: the hemisphere rays of the irradiance record computed for a
  pixel's visible point, with ``index`` = iteration·``MAX_RECORD_RAYS`` + the ray.
* ``MLT_STREAM0 + k``: the independent paths of Metropolis methods (``pssmlt``'s bootstrap,
  ``erpt``'s path-tracing samples), under a seed of each iteration's own
  (``raylab.integrators._mltcommon``); their chains read the rows of a primary-sample-space
  vector instead (``make_pss_sampler``).

Dimensions of one sample
------------------------
* 0–1 pixel jitter, 2–3 lens (unused by the pinhole camera);
* from ``CAMERA_DIM0`` on, ``DIMS_PER_BOUNCE`` = 7 per camera vertex, the path tracer's layout
  (``raylab.integrators._pathcommon``): light selection and position (3, for next-event
  estimation, BDPT's s = 1), BSDF lobe and direction (3), Russian roulette (1) — so BDPT's
  camera sub-path sees the same numbers as ``pt-mis`` and a QMC sampler stratifies both alike;
* from ``LIGHT_DIM0`` on, the light sub-path: ``EMISSION_DIMS`` = 5 for the emitter choice,
  position and direction, then ``LIGHT_DIMS_PER_BOUNCE`` = 4 per vertex (lobe, direction,
  roulette). ``LIGHT_DIM0`` lies above any dimension a camera path of 9 000 vertices could reach.
* ``LIGHT_CHOICE_DIM`` (= ``LIGHT_DIM0`` − 1, out of a camera path's reach too): BDPT with a
  ``light_fraction`` below 1, whether this camera sample traces a light sub-path.
"""
CAMERA_DIM0 = 4
DIMS_PER_BOUNCE = 7
LIGHT_DIM0 = 1 << 16
LIGHT_CHOICE_DIM = LIGHT_DIM0 - 1
EMISSION_DIMS = 5
LIGHT_DIMS_PER_BOUNCE = 4
LIGHT_STREAM0 = 1 << 40
PHOTON_STREAM0 = 1 << 41
IRRADIANCE_STREAM0 = 1 << 42
MAX_RECORD_RAYS = 1 << 16
MLT_STREAM0 = 1 << 43
