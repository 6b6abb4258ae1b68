"""Chi-square goodness-of-fit test of a sampler against its pdf (after Mitsuba 3's ``chi2.py``).

A sampler that draws points x = T(u) and claims the density p(x) is tested by binning many
samples over a 2D parametrisation of the domain and comparing the counts with the expected
counts N·∫_cell p, obtained by integrating p numerically over each cell. If the sampler's true
density differs from p anywhere on a scale the cells resolve, the counts disagree and the
test fails; a correct pair fails with probability ``alpha``.

Usage::

    from raylab.testing.chi2 import ChiSquareTest, SphericalDomain
    from raylab.sampling.warp import warp_sample, warp_pdf
    t = ChiSquareTest(SphericalDomain(),
                      lambda u: warp_sample("phong_lobe", u, e=10.0),
                      lambda w: warp_pdf("phong_lobe", w, e=10.0))
    assert t.run(alpha=1e-5), t.message

Steps (``run``):

1. ``tabulate_histogram``: ``sample_count`` points from ``sample_func(u)`` with u from
   ``raylab.core.rng.uniform_array(seed, ...)``; rows with a NaN/inf, or outside the domain,
   are counted as *missing* (a sampler signals a failed sample with a NaN row).
2. ``tabulate_pdf``: each cell's probability by adaptive composite Gauss-Legendre quadrature
   (2×2 nodes on each of ``ires``² sub-cells; a rank-1 lattice of as many nodes in cells a
   discontinuity crosses), sub-cells doubled per axis for the cells whose estimate still changes by
   more than ``quad_tol`` standard deviations of their count, up to ``max_levels`` times, so
   pdfs with discontinuities (hemisphere edges, triangle edges, the lecture Phong fold) are
   integrated accurately where they are cut. Cells whose observed count disagrees with the
   estimate by more than 3 sigma (or got samples where the estimate is 0) are integrated
   again on up to ``extra_levels`` finer grids, worst first within a fixed budget (a thin
   sliver of support can hide between quadrature nodes; refinement only makes the
   expectation more exact).
3. Cells with expected count < 5 are pooled (in order of increasing expectation) until the
   pooled expectation reaches 5. Observed samples in a cell whose expected count is exactly 0
   fail the test at once (the sampler goes where its pdf says it never goes). When samples
   are missing or the pdf integrates to less than 1 - ``pdf_tol``, one more cell compares the
   missing count with N·(1 - ∫p); a pdf integrating to more than 1 + ``pdf_tol`` fails.
4. Pearson's statistic against chi²(dof = cells - 1); the test passes if p-value >= the Šidák
   corrected level ``1 - (1 - alpha)^(1/test_count)``. On failure ``message`` lists the
   statistic, the p-value and the worst cells with their parameter ranges.

Domains: ``SphericalDomain`` bins directions by (cos θ, φ), which are equal-area coordinates
(dω = d(cos θ) dφ), so the solid-angle pdf is integrated with unit Jacobian.
``PlanarDomain(bounds)`` bins 2D points (the first two columns of the sampler output), for
area samplers (disk, triangle in barycentric (b1, b2), rectangle). Any object with ``bounds``,
``to_params``, ``from_params`` and ``jacobian`` works as a domain.

References
----------
.. [1] W. Jakob et al., Mitsuba 3, ``src/python/python/chi2.py`` (``ChiSquareTest``).
.. [2] M. Pharr, W. Jakob, G. Humphreys, pbrt-v4, ``src/pbrt/bsdfs_test.cpp`` (``Chi2Test``).
"""
from typing import NamedTuple

import numpy as np
from scipy import stats as _st

from raylab.core.rng import uniform_array
from raylab.testing.stats import sidak_alpha

DEFAULT_CHI2_ALPHA = 1e-5
"""Default significance of ``ChiSquareTest.run`` (false-failure probability of a correct pair)."""


class SphericalDomain:
    """Unit directions, parametrised by (cos θ, φ) ∈ [-1, 1] × [-π, π] (equal-area)."""

    name = "sphere"
    labels = ("cos θ", "φ")
    bounds = ((-1.0, 1.0), (-np.pi, np.pi))
    point_dim = 3

    def default_res(self, res):
        return (res, 2 * res)

    def to_params(self, points):
        """(N, 3) unit vectors -> ((N, 2) params, bool mask of rows that are valid unit vectors)."""
        p = np.asarray(points, dtype=np.float64)
        if p.ndim != 2 or p.shape[1] != 3:
            raise ValueError(f"spherical domain: sampler must return shape (N, 3), got {p.shape}")
        ok = np.all(np.isfinite(p), axis=1)
        norm = np.linalg.norm(np.where(ok[:, None], p, 0.0), axis=1)
        bad_norm = ok & (np.abs(norm - 1.0) > 1e-6)
        if np.any(bad_norm):
            i = int(np.flatnonzero(bad_norm)[0])
            raise AssertionError(f"sampler returned {int(bad_norm.sum())} non-unit directions, e.g. "
                                 f"row {i}: {p[i].tolist()} (|w| = {norm[i]:.9g})")
        q = np.empty((p.shape[0], 2))
        q[:, 0] = np.clip(p[:, 2], -1.0, 1.0)
        q[:, 1] = np.arctan2(p[:, 1], p[:, 0])
        return q, ok

    def from_params(self, q):
        z = q[:, 0]
        r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
        return np.column_stack([r * np.cos(q[:, 1]), r * np.sin(q[:, 1]), z])

    def jacobian(self, q):
        return np.ones(q.shape[0])


class PlanarDomain:
    """2D points in an axis-aligned box ``bounds = ((x0, x1), (y0, y1))``; uses columns 0 and 1."""

    name = "plane"
    labels = ("x", "y")
    point_dim = 2

    def __init__(self, bounds=((-1.0, 1.0), (-1.0, 1.0))):
        b = np.asarray(bounds, dtype=np.float64)
        if b.shape != (2, 2) or not np.all(b[:, 1] > b[:, 0]):
            raise ValueError(f"bounds must be ((x0, x1), (y0, y1)) with x1 > x0, y1 > y0, got {bounds}")
        self.bounds = tuple(map(tuple, b))

    def default_res(self, res):
        return (res, res)

    def to_params(self, points):
        p = np.asarray(points, dtype=np.float64)
        if p.ndim != 2 or p.shape[1] < 2:
            raise ValueError(f"planar domain: sampler must return shape (N, >=2), got {p.shape}")
        q = np.ascontiguousarray(p[:, :2])
        return q, np.all(np.isfinite(p), axis=1)

    def from_params(self, q):
        return q

    def jacobian(self, q):
        return np.ones(q.shape[0])


class ChiSquareResult(NamedTuple):
    passed: bool
    p_value: float
    alpha: float          # the Šidák-corrected level the p-value was compared with
    statistic: float
    dof: int
    pooled_in: int        # cells merged into pooled cells
    pooled_out: int       # pooled cells formed
    pdf_integral: float
    n_missing: int        # NaN / out-of-domain samples
    message: str


class ChiSquareTest:
    """Chi-square test of ``sample_func`` against ``pdf_func`` on ``domain`` (Mitsuba-style).

    Parameters
    ----------
    domain : SphericalDomain, PlanarDomain or compatible
    sample_func : callable
        (N, sample_dim) array of uniforms -> (N, k) points (NaN rows = failed samples).
        A plain Python/NumPy function (e.g. wrapping a vectorised jitted kernel).
    pdf_func : callable
        (N, k) points -> (N,) densities with respect to the domain's measure (solid angle for
        ``SphericalDomain``, area for ``PlanarDomain``).
    sample_dim : int
        Columns of uniforms the sampler consumes.
    sample_count : int
        Number of samples (default 10⁶).
    res : int or (int, int)
        Cells along the first parameter (the second gets twice as many on the sphere); or
        both explicitly.
    ires : int
        Quadrature sub-cells per cell and axis at the first level (2 Gauss nodes each;
        doubled per refinement).
    seed : int
        Seed of the uniforms (``raylab.core.rng``).
    max_levels : int
        Refinement levels of the adaptive quadrature.
    quad_tol : float
        A cell is refined while its estimate changes by more than ``quad_tol`` standard
        deviations of its count (sqrt(N·p)).
    pdf_tol : float
        Allowed |∫p - 1| from quadrature alone.
    extra_levels : int
        Further refinements for the few cells whose counts disagree with their estimate
        (see ``tabulate_pdf``).
    rough_ratio : float
        A cell whose pdf values mix zero and non-zero (a support boundary), or vary by more
        than this factor (default: no limit), is refined down to ``max_levels``.
    """

    def __init__(self, domain, sample_func, pdf_func, sample_dim=2, sample_count=1_000_000, res=32,
                 ires=4, seed=0, max_levels=4, quad_tol=0.02, pdf_tol=1e-3, extra_levels=3,
                 rough_ratio=np.inf):
        if int(sample_count) < 1000:
            raise ValueError(f"sample_count must be >= 1000, got {sample_count}")
        if np.ndim(res) == 0:
            res = domain.default_res(int(res))
        self.res = (int(res[0]), int(res[1]))
        if min(self.res) < 1 or int(ires) < 1 or int(max_levels) < 0:
            raise ValueError("res and ires must be >= 1 and max_levels >= 0")
        self.domain = domain
        self.sample_func = sample_func
        self.pdf_func = pdf_func
        self.sample_dim = int(sample_dim)
        self.sample_count = int(sample_count)
        self.ires = int(ires)
        self.seed = int(seed)
        self.max_levels = int(max_levels)
        self.quad_tol = float(quad_tol)
        self.pdf_tol = float(pdf_tol)
        self.extra_levels = int(extra_levels)
        self.rough_ratio = float(rough_ratio)
        self.histogram = None
        self.expected = None
        self.n_missing = 0
        self.pdf_integral = None
        self.result = None
        self.message = ""

    # ---- step 1
    def tabulate_histogram(self):
        """Draw the samples and bin them (sets ``histogram`` and ``n_missing``)."""
        n = self.sample_count
        u = uniform_array(self.seed, n, self.sample_dim)
        pts = np.asarray(self.sample_func(u))
        if pts.ndim != 2 or pts.shape[0] != n:
            raise ValueError(f"sample_func must return an (N={n}, k) array, got shape {pts.shape}")
        q, ok = self.domain.to_params(pts)
        (a0, a1), (b0, b1) = self.domain.bounds
        inside = ok & (q[:, 0] >= a0) & (q[:, 0] <= a1) & (q[:, 1] >= b0) & (q[:, 1] <= b1)
        q = q[inside]
        na, nb = self.res
        ia = np.minimum(((q[:, 0] - a0) * (na / (a1 - a0))).astype(np.int64), na - 1)
        ib = np.minimum(((q[:, 1] - b0) * (nb / (b1 - b0))).astype(np.int64), nb - 1)
        self.histogram = np.bincount(ia * nb + ib, minlength=na * nb).reshape(na, nb).astype(np.float64)
        self.n_missing = int(n - inside.sum())
        return self.histogram

    # ---- step 2
    def _cell_integrals(self, cells, k, lattice=False):
        """Integrate the pdf over the listed flat cell ids with 4k² nodes per cell.

        ``lattice=False``: composite 2-point Gauss-Legendre rule on k×k sub-cells (order h⁴,
        for smooth cells). ``lattice=True``: a rank-1 (Fibonacci-type) lattice of the same
        size with equal weights, whose nodes all have distinct coordinates, so an edge
        parallel to a cell side is resolved to 1/(4k²) of the cell instead of 1/(4k) (for
        cells a discontinuity crosses). Returns (probabilities, rough) where ``rough``
        marks cells whose values jump: zero and non-zero values mixed (a support boundary)
        or max/min > ``rough_ratio``.
        """
        (a0, a1), (b0, b1) = self.domain.bounds
        na, nb = self.res
        ha = (a1 - a0) / na
        hb = (b1 - b0) / nb
        if lattice:
            m = 4 * k * k
            gen = int(round(m / 1.6180339887498949))
            while np.gcd(gen, m) != 1:
                gen += 1
            i = np.arange(m)
            oa = (i + 0.5) / m
            ob = ((i * gen) % m + 0.5) / m
        else:
            # composite Gauss-Legendre: k sub-intervals per axis, 2 nodes each (order h^4)
            g = 0.5 / np.sqrt(3.0)
            offs = ((np.arange(k)[:, None] + 0.5 + np.array([-g, g])[None, :]) / k).ravel()
            oa, ob = np.meshgrid(offs, offs, indexing="ij")
            oa = oa.ravel()
            ob = ob.ravel()
        m = oa.size
        out = np.empty(cells.size)
        rough = np.empty(cells.size, dtype=bool)
        chunk = max(1, 2_000_000 // m)
        for s in range(0, cells.size, chunk):
            c = cells[s:s + chunk]
            ia = c // nb
            ib = c - ia * nb
            qa = a0 + (ia[:, None] + oa[None, :]) * ha
            qb = b0 + (ib[:, None] + ob[None, :]) * hb
            q = np.column_stack([qa.ravel(), qb.ravel()])
            pdf = np.asarray(self.pdf_func(self.domain.from_params(q)), dtype=np.float64).reshape(-1)
            if pdf.size != q.shape[0]:
                raise ValueError(f"pdf_func must return one value per point, got {pdf.size} for {q.shape[0]}")
            if not np.all(np.isfinite(pdf)) or np.any(pdf < 0.0):
                bad = np.flatnonzero(~np.isfinite(pdf) | (pdf < 0.0))[0]
                raise AssertionError(f"pdf_func returned {pdf[bad]!r} at parameters {q[bad].tolist()}")
            vals = (pdf * self.domain.jacobian(q)).reshape(c.size, m)
            out[s:s + chunk] = vals.mean(axis=1) * (ha * hb)
            vmin = vals.min(axis=1)
            vmax = vals.max(axis=1)
            jump = vmin == 0.0
            if np.isfinite(self.rough_ratio):
                jump |= vmax > self.rough_ratio * vmin
            # only where the cell can hold a noticeable number of samples
            rough[s:s + chunk] = (vmax * (ha * hb) * self.sample_count > 0.1) & jump
        return out, rough

    def tabulate_pdf(self):
        """Integrate the pdf over every cell (sets ``expected`` counts and ``pdf_integral``).

        Level 0 uses ``ires``² sub-cells of 2×2 Gauss-Legendre nodes per cell. A cell is
        integrated again with twice the sub-cells per axis while its estimate changes by
        more than ``quad_tol`` standard deviations of its count, or while it is ``rough``
        (its values mix zero and non-zero, i.e. the edge of the support crosses it: two node
        grids alone can agree by coincidence for a step edge parallel to the cells), up to
        ``max_levels`` times; rough cells switch to lattice nodes (see ``_cell_integrals``).

        Then, if the histogram exists, cells whose count disagrees with the estimate by more
        than 3 sigma, or that got samples where the estimate is 0 (a discontinuity cutting a
        thin sliver off the cell can hide between the nodes), get up to ``extra_levels``
        further doublings, worst cells first, within a budget of 8M pdf evaluations and only
        while at most a tenth of the occupied cells disagree (more means the pdf is wrong).
        This only makes the expected counts more exact; a wrong pdf stays wrong.
        """
        na, nb = self.res
        cells = np.arange(na * nb)
        kcell = np.full(cells.size, self.ires)
        prob, rough = self._cell_integrals(cells, self.ires)
        todo = cells
        n = self.sample_count
        for _ in range(self.max_levels):
            k = 2 * int(kcell[todo[0]])
            new = np.empty(todo.size)
            was_rough = rough
            rough = np.empty(todo.size, dtype=bool)
            for lat in (False, True):
                sel = was_rough == lat
                if np.any(sel):
                    new[sel], rough[sel] = self._cell_integrals(todo[sel], k, lattice=lat)
            kcell[todo] = k
            change = np.abs(new - prob[todo]) * n
            tol = self.quad_tol * np.sqrt(np.maximum(new * n, 1.0))
            prob[todo] = new
            keep = (change > tol) | rough
            todo = todo[keep]
            rough = rough[keep]
            if todo.size == 0:
                break
        if self.histogram is not None:
            obs = self.histogram.ravel()
            kmax = self.ires * 2 ** (self.max_levels + self.extra_levels)
            budget = 8_000_000                      # pdf evaluations for the whole stage
            used = (obs > 0) | (prob > 0)
            for _ in range(self.extra_levels):
                e = prob * n
                z = np.abs(obs - e) / np.sqrt(np.maximum(e, 1.0))
                z[(e == 0.0) & (obs > 0)] = np.inf
                bad = np.flatnonzero((z > 3.0) & (kcell < kmax))
                # many disagreeing cells: the pdf is wrong, not the quadrature
                if bad.size == 0 or bad.size > max(8, used.sum() // 10) or budget <= 0:
                    break
                # samples where the estimate is 0: jump to the finest regular level at once
                zero = bad[np.isinf(z[bad])]
                kcell[zero] = np.maximum(kcell[zero], self.ires * 2 ** max(self.max_levels - 1, 0))
                bad = bad[np.argsort(-z[bad], kind="stable")]
                for k in np.unique(kcell[bad]):
                    cost = 16 * int(k) * int(k)     # nodes per cell at 2k sub-cells per axis
                    sel = bad[kcell[bad] == k][:max(0, budget // cost)]
                    if sel.size == 0:
                        continue
                    budget -= cost * sel.size
                    new, _ = self._cell_integrals(sel, 2 * int(k), lattice=True)
                    change = np.abs(new - prob[sel]) * n
                    prob[sel] = new
                    kcell[sel] = 2 * k
                    # converged cells are not refined again: their disagreement is real
                    done = (change <= self.quad_tol * np.sqrt(np.maximum(new * n, 1.0))) & \
                        ((new > 0.0) | (obs[sel] == 0))
                    kcell[sel[done]] = kmax
        self.expected = prob.reshape(na, nb) * n
        self.pdf_integral = float(prob.sum())
        return self.expected

    # ---- steps 3-4
    def _describe_cell(self, c):
        (a0, a1), (b0, b1) = self.domain.bounds
        na, nb = self.res
        ia, ib = divmod(int(c), nb)
        ha = (a1 - a0) / na
        hb = (b1 - b0) / nb
        la, lb = self.domain.labels
        return (f"{la} in [{a0 + ia * ha:+.4f}, {a0 + (ia + 1) * ha:+.4f}], "
                f"{lb} in [{b0 + ib * hb:+.4f}, {b0 + (ib + 1) * hb:+.4f}]")

    def run(self, alpha=DEFAULT_CHI2_ALPHA, test_count=1, min_expected=5.0):
        """Run the test; returns True if it passes. Details in ``result`` and ``message``.

        Parameters
        ----------
        alpha : float
            Family-wise significance (false-failure probability of a correct sampler).
        test_count : int
            Number of tests sharing ``alpha`` (Šidák correction).
        min_expected : float
            Cells with a smaller expected count are pooled.
        """
        if self.histogram is None:
            self.tabulate_histogram()
        if self.expected is None:
            self.tabulate_pdf()
        level = sidak_alpha(alpha, test_count)
        n = self.sample_count
        obs = self.histogram.ravel()
        exp = self.expected.ravel()
        head = (f"chi-square test on the {self.domain.name} ({self.res[0]}x{self.res[1]} cells, "
                f"{n} samples, seed {self.seed}): pdf integral {self.pdf_integral:.6f}, "
                f"{self.n_missing} missing samples")

        def fail(msg, stat=float("nan"), dof=0, pin=0, pout=0):
            self.message = head + "\nFAILED: " + msg
            self.result = ChiSquareResult(False, 0.0, level, stat, dof, pin, pout, self.pdf_integral,
                                          self.n_missing, self.message)
            return False

        zero = (exp == 0.0) & (obs > 0)
        if np.any(zero):
            ids = np.flatnonzero(zero)
            worst = ids[np.argsort(-obs[ids])[:5]]
            lines = "\n".join(f"  {int(obs[c])} samples in {self._describe_cell(c)}" for c in worst)
            return fail(f"{int(obs[ids].sum())} samples fell in {ids.size} cells where the pdf is 0:\n{lines}")
        if self.pdf_integral > 1.0 + self.pdf_tol:
            return fail(f"the pdf integrates to {self.pdf_integral:.6f} > 1 over the domain")

        # pool small cells, smallest expectation first [Mitsuba chi2.py]
        keep = exp > 0.0
        o = obs[keep]
        e = exp[keep]
        ids = np.flatnonzero(keep)
        order = np.argsort(e, kind="stable")
        o, e, ids = o[order], e[order], ids[order]
        groups_o, groups_e, groups_id = [], [], []
        acc_o = acc_e = 0.0
        pooled_in = pooled_out = 0
        small = e < min_expected
        for j in np.flatnonzero(small):
            acc_o += o[j]
            acc_e += e[j]
            pooled_in += 1
            if acc_e >= min_expected:
                groups_o.append(acc_o)
                groups_e.append(acc_e)
                groups_id.append(-1)
                pooled_out += 1
                acc_o = acc_e = 0.0
        big = np.flatnonzero(~small)
        groups_o.extend(o[big].tolist())
        groups_e.extend(e[big].tolist())
        groups_id.extend(ids[big].tolist())
        if acc_e > 0.0:
            if groups_e:   # leftover pool joins the smallest group formed
                groups_o[0] += acc_o
                groups_e[0] += acc_e
            else:
                groups_o.append(acc_o)
                groups_e.append(acc_e)
                groups_id.append(-1)
        missing_exp = n * (1.0 - self.pdf_integral)
        if self.n_missing > 0 or missing_exp > n * self.pdf_tol:
            if missing_exp <= 0.0:
                return fail(f"{self.n_missing} samples were NaN or outside the domain although the "
                            f"pdf integrates to {self.pdf_integral:.6f}")
            groups_o.append(float(self.n_missing))
            groups_e.append(max(missing_exp, 1e-300))
            groups_id.append(-2)
        go = np.array(groups_o)
        ge = np.array(groups_e)
        terms = (go - ge) ** 2 / ge
        stat = float(terms.sum())
        dof = int(go.size - 1)
        if dof < 1:
            return fail("fewer than two usable cells: increase sample_count or res")
        p = float(_st.chi2.sf(stat, dof))
        passed = p >= level
        worst = np.argsort(-terms)[:6]
        rows = []
        for g in worst:
            gid = groups_id[g]
            where = ("pooled small cells" if gid == -1 else
                     "missing samples (NaN / outside domain)" if gid == -2 else self._describe_cell(gid))
            z = (go[g] - ge[g]) / np.sqrt(ge[g])
            rows.append(f"  obs {go[g]:9.0f}  exp {ge[g]:11.2f}  z {z:+8.2f}   {where}")
        summary = (f"statistic {stat:.1f}, dof {dof}, p-value {p:.3g}, level {level:.3g} "
                   f"(alpha {alpha:g} over {test_count} tests); pooled {pooled_in} cells into {pooled_out}")
        self.message = head + ("\npassed: " if passed else "\nFAILED: ") + summary + \
            "\nworst cells:\n" + "\n".join(rows)
        self.result = ChiSquareResult(bool(passed), p, level, stat, dof, pooled_in, pooled_out,
                                      self.pdf_integral, self.n_missing, self.message)
        return bool(passed)

    def save_plot(self, path):
        """Write observed, expected and (obs - exp)/sqrt(exp) maps side by side (for debugging)."""
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        if self.histogram is None or self.expected is None:
            self.run()
        fig, ax = plt.subplots(1, 3, figsize=(12, 3.5))
        ext = [*self.domain.bounds[1], *self.domain.bounds[0]]
        vmax = max(self.histogram.max(), self.expected.max())
        for a, img, title in ((ax[0], self.histogram, "observed"), (ax[1], self.expected, "expected")):
            im = a.imshow(img, origin="lower", extent=ext, aspect="auto", vmin=0, vmax=vmax)
            a.set_title(title)
            fig.colorbar(im, ax=a)
        z = (self.histogram - self.expected) / np.sqrt(np.maximum(self.expected, 1.0))
        im = ax[2].imshow(z, origin="lower", extent=ext, aspect="auto", cmap="coolwarm", vmin=-5, vmax=5)
        ax[2].set_title("(obs - exp)/sqrt(exp)")
        fig.colorbar(im, ax=ax[2])
        for a in ax:
            a.set_xlabel(self.domain.labels[1])
            a.set_ylabel(self.domain.labels[0])
        fig.tight_layout()
        fig.savefig(path, dpi=80)
        plt.close(fig)


def chi2_test(domain, sample_func, pdf_func, alpha=DEFAULT_CHI2_ALPHA, test_count=1, **kwargs):
    """Build and run a ``ChiSquareTest``; returns its ``ChiSquareResult``."""
    t = ChiSquareTest(domain, sample_func, pdf_func, **kwargs)
    t.run(alpha=alpha, test_count=test_count)
    return t.result


def assert_chi2(domain, sample_func, pdf_func, alpha=DEFAULT_CHI2_ALPHA, test_count=1, **kwargs):
    """Run a ``ChiSquareTest`` and raise AssertionError with its report if it fails."""
    r = chi2_test(domain, sample_func, pdf_func, alpha=alpha, test_count=test_count, **kwargs)
    if not r.passed:
        raise AssertionError(r.message)
    return r
