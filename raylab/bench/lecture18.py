"""The lecture's closing table, measured (Lecture §18).

The lecture ends with its authors' ratings of five methods, "functionality / speed / simplicity,
IMHO", each on a 0–10 scale (``LECTURE_ROWS``). This module measures the three for every radiance
method raylab registers and turns them into the same scales by written rules:

functionality
    One small scene per light-transport effect (``EFFECTS``). A method renders an effect when its
    error against the reference keeps falling with time: from the short to the long equal-time
    budget (4× longer) the relMSE in excess of the reference's own noise floor must fall to
    ``FALLS`` of its value or below (an unbiased method falls to about 1/4, a consistent one like
    PPM to about 4^(−2/3) ≈ 0.4; a missing path class or a bias stalls near 1), or already be
    within ``AT_FLOOR`` × the floor. Score: 10 × the fraction of effects rendered.
speed
    Equal-time relMSE at the long budget on the public Mitsuba reference scenes (``SPEED_SCENES``),
    their geometric mean ``g``. Score: 10 for the best method, ``SPEED_PER_DECADE`` points less per
    decade of ``g`` (at equal time a decade of relMSE is 10× the render time of an unbiased
    method), clipped at 0.
simplicity
    Code lines (not blank, comment or docstring) of the modules a method's own modules import,
    transitively within raylab, less the modules every radiance method imports (scene, BVH,
    camera, film, driver: the common core). Score: 10 for the fewest lines,
    ``SIMPLICITY_PER_DOUBLING`` points less per doubling, clipped at 0. The options a user can set
    (every one has a default) are counted beside it.

The counts are per module, not per function: methods defined in one module (pt-cosine and pt-mis
in ``path.py``, ppm / sppm / pt-ppm in ``ppm.py``) share one count.
"""
import ast
import math
import pathlib
from dataclasses import dataclass

import numpy as np

FALLS = 0.6
AT_FLOOR = 2.0
SPEED_PER_DECADE = 4.0
SIMPLICITY_PER_DOUBLING = 2.0
SPEED_SCENES = ("cornell", "veach-mis", "caustic")


@dataclass(frozen=True)
class Effect:
    key: str
    label: str
    scene: str


EFFECTS = (
    Effect("diffuse", "diffuse interreflection", "cornell"),
    Effect("glossy", "glossy reflection of small lights", "veach-mis"),
    Effect("caustic", "caustics seen directly", "caustic"),
    Effect("sds", "caustics seen in a mirror (SDS)", "caustic-mirror"),
    Effect("gap", "light through a narrow gap", "gap"),
    Effect("point", "a point light", "cornell-point"),
)

# The lecture's rows: (row, the registered method that is it, (functionality, speed, simplicity)).
LECTURE_ROWS = (
    ("PT without shadow rays", "pt-cosine", (10, 2, 10)),
    ("PT + LT", "pt-lt", (8, 8, 8)),
    ("PPM alone", "ppm", (10, 5, 5)),
    ("PT + PPM for caustics", "pt-ppm", (10, 8, 5)),
    ("(PT + PM + FG + IC) + PPM for caustics", "pm-fg-ic-ppm", (10, 10, 2)),
)


# ---- functionality and speed from a benchmark ---------------------------------------------------

def effect_verdicts(result):
    """Per (method, effect key): a dict with the short and long budget's relMSE, the reference
    floor, the excess ratio long/short and ``ok`` (the rule in the module docstring)."""
    rows = [r for r in result.table() if r["budget_kind"] == "time"]
    scene_to_effect = {e.scene: e.key for e in EFFECTS}
    out = {}
    for key in {(r["integrator"], r["scene"]) for r in rows}:
        integ, scene = key
        if scene not in scene_to_effect:
            continue
        rs = sorted((r for r in rows if (r["integrator"], r["scene"]) == key), key=lambda r: r["budget"])
        ref = result.references.get(scene)
        floor = float(ref.floor) if ref is not None else math.nan
        short, long_ = rs[0]["relmse"], rs[-1]["relmse"]
        ex_short, ex_long = max(short - floor, 0.0), max(long_ - floor, 0.0)
        ratio = ex_long / ex_short if ex_short > 0 else (0.0 if ex_long == 0 else math.inf)
        ok = bool(np.isfinite(long_) and (ratio <= FALLS or long_ <= AT_FLOOR * floor)) and len(rs) > 1
        out[(integ, scene_to_effect[scene])] = dict(short=short, long=long_, floor=floor, ratio=ratio, ok=ok,
                                                    t_short=rs[0]["budget"], t_long=rs[-1]["budget"])
    return out


def speed_errors(result):
    """Per method: the geometric mean over ``SPEED_SCENES`` of the long budget's relMSE (NaN when a
    scene is missing from the run)."""
    rows = [r for r in result.table() if r["budget_kind"] == "time" and r["scene"] in SPEED_SCENES]
    out = {}
    for integ in {r["integrator"] for r in rows}:
        errs = []
        for scene in SPEED_SCENES:
            rs = [r for r in rows if r["integrator"] == integ and r["scene"] == scene]
            errs.append(max(rs, key=lambda r: r["budget"])["relmse"] if rs else math.nan)
        out[integ] = float(np.exp(np.mean(np.log(errs)))) if all(np.isfinite(errs)) and min(errs) > 0 else math.nan
    return out


def log_scale(values, per_factor, factor, lower_is_better=True):
    """10 for the best value, ``per_factor`` points less per ``factor``× worse, clipped to [0, 10]."""
    finite = [v for v in values.values() if np.isfinite(v) and v > 0]
    if not finite:
        return {k: math.nan for k in values}
    best = min(finite) if lower_is_better else max(finite)
    out = {}
    for k, v in values.items():
        if not (np.isfinite(v) and v > 0):
            out[k] = math.nan
            continue
        worse = v / best if lower_is_better else best / v
        out[k] = float(np.clip(10.0 - per_factor * math.log(worse) / math.log(factor), 0.0, 10.0))
    return out


# ---- simplicity from the source ----------------------------------------------------------------

def _package_root():
    return pathlib.Path(__file__).resolve().parents[1]


def _module_path(modname):
    parts = modname.split(".")[1:]
    root = _package_root()
    if not parts:
        return root / "__init__.py"
    rel = pathlib.Path(*parts)
    for cand in (root / rel.with_suffix(".py"), root / rel / "__init__.py"):
        if cand.is_file():
            return cand
    return None


# The registry's package __init__ imports every integrator so they register; no method runs it.
_NOT_FOLLOWED = {"raylab.integrators"}


def _imports(modname):
    """raylab modules that ``modname`` imports anywhere in its body (lazy imports included)."""
    path = _module_path(modname)
    if path is None:
        return set()
    tree = ast.parse(path.read_text(), str(path))
    pkg = modname if path.name == "__init__.py" else modname.rpartition(".")[0]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.startswith("raylab"))
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = pkg.split(".")
                base = ".".join(parts[:len(parts) - node.level + 1] + ([base] if base else []))
            if not base.startswith("raylab"):
                continue
            for a in node.names:
                sub = f"{base}.{a.name}"
                found.add(sub if _module_path(sub) is not None and sub != base else base)
    return {m for m in found if _module_path(m) is not None and m not in _NOT_FOLLOWED}


def module_closure(modnames):
    """The raylab modules reachable from ``modnames`` by imports."""
    seen, todo = set(), list(modnames)
    while todo:
        m = todo.pop()
        if m in seen:
            continue
        seen.add(m)
        todo.extend(_imports(m) - seen)
    return seen


def code_lines(modname):
    """Lines of ``modname`` that are code: not blank, not a comment, not inside a docstring."""
    path = _module_path(modname)
    text = path.read_text()
    tree = ast.parse(text, str(path))
    doc = set()
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if isinstance(body, list) and body and isinstance(body[0], ast.Expr) \
                and isinstance(body[0].value, ast.Constant) and isinstance(body[0].value.value, str):
            doc.update(range(body[0].lineno, body[0].end_lineno + 1))
    return sum(1 for i, line in enumerate(text.splitlines(), 1)
               if line.strip() and not line.strip().startswith("#") and i not in doc)


def _defining_module(fn):
    """The module a function (or a ``functools.partial`` of one) is defined in."""
    return getattr(fn, "func", fn).__module__


def method_modules(name):
    """The modules that define integrator ``name`` (its parameters, pass or iterative method)."""
    from raylab.integrators import registry
    integ = registry.get(name)
    mods = {_defining_module(integ.make_params)}
    if integ.render_pass is not None:
        mods.add(_defining_module(integ.render_pass))
    if integ.method is not None:
        mods.add(type(integ.method).__module__)
    return mods


def method_options(name, frozen=None):
    """The options integrator ``name`` accepts (``render(..., NAME=value)`` / ``--opt``), found by
    asking its ``make_params`` (each calls ``common.check_opts`` with its allowed names)."""
    import sys
    from raylab.integrators import common, registry
    from raylab.scene import load

    class _Allowed(Exception):
        pass

    def capture(opts, allowed, integrator):
        raise _Allowed(tuple(allowed))

    frozen = frozen if frozen is not None else load("cornell")
    original = common.check_opts
    patched = [m for n, m in list(sys.modules.items())
               if n.startswith("raylab.integrators") and getattr(m, "check_opts", None) is original]
    try:
        for m in patched:
            m.check_opts = capture
        try:
            registry.get(name).make_params(frozen, dict(max_depth=None, rr_depth=None,
                                                        features=common.scene_features(frozen)))
        except _Allowed as e:
            return tuple(sorted(set(e.args[0])))
        return ()
    finally:
        for m in patched:
            m.check_opts = original


def simplicity(methods):
    """Per method: own code lines (closure less the common core), options, and the modules counted."""
    closures = {m: module_closure(method_modules(m)) for m in methods}
    core = set.intersection(*closures.values()) if closures else set()
    lines = {mod: code_lines(mod) for c in closures.values() for mod in c}
    from raylab.scene import load
    frozen = load("cornell")
    out = {}
    for m, c in closures.items():
        own = sorted(c - core)
        out[m] = dict(lines=sum(lines[x] for x in own), modules=own, options=method_options(m, frozen))
    out["_core"] = dict(lines=sum(lines[x] for x in core), modules=sorted(core))
    return out


# ---- the table -----------------------------------------------------------------------------------

def scores(result, methods=None):
    """The measured 0–10 scores and what they come from, per method of the run."""
    verdicts = effect_verdicts(result)
    methods = sorted(methods or {k[0] for k in verdicts})
    effects = [e.key for e in EFFECTS if any((m, e.key) in verdicts for m in methods)]
    simp = simplicity(methods)
    speed_err = speed_errors(result)
    speed = log_scale({m: speed_err.get(m, math.nan) for m in methods}, SPEED_PER_DECADE, 10.0)
    simple = log_scale({m: float(simp[m]["lines"]) for m in methods}, SIMPLICITY_PER_DOUBLING, 2.0)
    out = {}
    for m in methods:
        done = [verdicts[(m, e)]["ok"] for e in effects if (m, e) in verdicts]
        out[m] = dict(functionality=10.0 * sum(done) / len(done) if done else math.nan,
                      speed=speed[m], simplicity=simple[m], speed_relmse=speed_err.get(m, math.nan),
                      lines=simp[m]["lines"], options=len(simp[m]["options"]),
                      renders=[e for e in effects if verdicts.get((m, e), {}).get("ok")],
                      misses=[e for e in effects if (m, e) in verdicts and not verdicts[(m, e)]["ok"]])
    return dict(methods=out, verdicts=verdicts, effects=effects, core_lines=simp["_core"]["lines"])


def _fmt(v):
    return "–" if not np.isfinite(v) else f"{v:.0f}"


def disagreements(sc):
    """The lecture rows whose measured score differs from the lecture's by 3 or more, with why."""
    notes = []
    labels = {e.key: e.label for e in EFFECTS}
    for row, m, (f, s, p) in LECTURE_ROWS:
        if m not in sc["methods"]:
            continue
        r = sc["methods"][m]
        for what, theirs, ours in (("functionality", f, r["functionality"]), ("speed", s, r["speed"]),
                                   ("simplicity", p, r["simplicity"])):
            if np.isfinite(ours) and abs(ours - theirs) >= 3:
                why = ""
                if what == "functionality":
                    why = ("misses: " + ", ".join(labels[e] for e in r["misses"])) if r["misses"] else \
                        "renders every effect scene"
                elif what == "speed":
                    why = f"geometric-mean relMSE {r['speed_relmse']:.2e} at equal time"
                else:
                    why = f"{r['lines']} own code lines"
                notes.append(f"{row} ({m}): {what} lecture {theirs}, measured {ours:.0f} — {why}")
    return notes


def markdown(sc, result):
    """The Markdown report: the lecture's table beside the measured one, the effects per method,
    and the equal-time relMSE per scene."""
    verdicts, effects, methods = sc["verdicts"], sc["effects"], sc["methods"]
    labels = {e.key: e.label for e in EFFECTS}
    lines = ["| lecture row | method | lecture: functionality / speed / simplicity | measured | "
             "effects rendered | relMSE (geo. mean) | own code lines | options |",
             "|---|---|---|---|---|---|---|---|"]
    for row, m, rating in LECTURE_ROWS:
        if m in methods:
            r = methods[m]
            lines.append(f"| {row} | `{m}` | {' / '.join(map(str, rating))} | "
                         f"{_fmt(r['functionality'])} / {_fmt(r['speed'])} / {_fmt(r['simplicity'])} | "
                         f"{len(r['renders'])}/{len(effects)} | {r['speed_relmse']:.2e} | {r['lines']} | {r['options']} |")
    lecture_methods = {m for _, m, _ in LECTURE_ROWS}
    for m in sorted(set(methods) - lecture_methods):
        r = methods[m]
        lines.append(f"| | `{m}` | | {_fmt(r['functionality'])} / {_fmt(r['speed'])} / {_fmt(r['simplicity'])} | "
                     f"{len(r['renders'])}/{len(effects)} | {r['speed_relmse']:.2e} | {r['lines']} | {r['options']} |")
    lines += ["", f"Common core every method imports (scene, acceleration, camera, film, driver): "
                  f"{sc['core_lines']} code lines, not counted in any row.", ""]
    if verdicts:
        t_short, t_long = next(iter(verdicts.values()))["t_short"], next(iter(verdicts.values()))["t_long"]
        lines += [f"Per effect: relMSE at {t_long:g} s; ↓ when its excess over the reference noise fell "
                  f"to ≤ {FALLS} of the {t_short:g} s value, ✗ when it did not (it stalled); then that ratio "
                  f"(about 0.25 for an unbiased method, 0.4 for a consistent one, 1 for a stall).", "",
                  "| method | " + " | ".join(labels[e] for e in effects) + " |",
                  "|---|" + "---|" * len(effects)]
        for m in sorted(methods):
            cells = []
            for e in effects:
                v = verdicts.get((m, e))
                cells.append("" if v is None else f"{v['long']:.1e} {'↓' if v['ok'] else '✗'} {v['ratio']:.2f}")
            lines.append(f"| `{m}` | " + " | ".join(cells) + " |")
    notes = disagreements(sc)
    if notes:
        lines += ["", "Where the measurement and the lecture disagree (by 3 points or more):", ""]
        lines += [f"- {n}" for n in notes]
    return "\n".join(lines)


def plot_table(sc, path, machine=""):
    """Three bar panels (functionality, speed, simplicity): the lecture's rating beside the measured
    one for each lecture row, and the measured one for the other methods."""
    from raylab.bench.plots import _plt
    plt = _plt()
    methods = sc["methods"]
    rows = [(row, m, rating) for row, m, rating in LECTURE_ROWS if m in methods]
    others = sorted(set(methods) - {m for _, m, _ in rows})
    names = [m for _, m, _ in rows] + others
    fig, axes = plt.subplots(1, 3, figsize=(15, 0.38 * len(names) + 1.8), sharey=True)
    y = np.arange(len(names))
    for k, (ax, what) in enumerate(zip(axes, ("functionality", "speed", "simplicity"))):
        ours = [methods[m][what] for m in names]
        theirs = [rating[k] for _, _, rating in rows] + [np.nan] * len(others)
        ax.barh(y - 0.2, np.nan_to_num(ours), 0.4, color="tab:blue", label="measured")
        ax.barh(y + 0.2, theirs, 0.4, color="tab:orange", label="lecture (IMHO)")
        ax.set_xlim(0, 10.5)
        ax.set_title(what)
        ax.grid(True, axis="x", alpha=0.3)
    axes[0].set_yticks(y)
    axes[0].set_yticklabels([f"{row}\n({m})" if row else m for row, m in
                             [(r, m) for r, m, _ in rows] + [("", m) for m in others]], fontsize=8)
    axes[0].invert_yaxis()
    axes[0].legend(loc="lower right", fontsize=8)
    fig.suptitle("Lecture §18: functionality / speed / simplicity, the lecture's ratings and the measured ones"
                 + (f"  [{machine}]" if machine else ""), fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_effect_grid(result, path, methods, budget_label):
    """Every method (rows) × effect scene (columns) at one equal-time budget, the reference on top."""
    from raylab.bench.plots import _plt
    from raylab.image import tonemap_srgb
    plt = _plt()
    effects = [e for e in EFFECTS if e.scene in result.references]
    rows = ["reference"] + list(methods)
    fig, axes = plt.subplots(len(rows), len(effects), figsize=(1.7 * len(effects) + 1.2, 1.6 * len(rows)),
                             squeeze=False)
    for j, e in enumerate(effects):
        ref = result.references[e.scene]
        for i, m in enumerate(rows):
            ax = axes[i, j]
            img = ref.image if m == "reference" and ref is not None else \
                result.images.get((e.scene, m, budget_label))
            if img is not None:
                ax.imshow(tonemap_srgb(np.asarray(img)), interpolation="nearest")
            ax.set_xticks([]), ax.set_yticks([])
            if i == 0:
                ax.set_title(e.label, fontsize=7)
            if j == 0:
                ax.set_ylabel(m, fontsize=7)
    fig.suptitle(f"every method × every effect at equal time ({budget_label})", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def plot_error_curves(result, path, machine=""):
    """relMSE against time on every effect scene, one curve per method."""
    from raylab.bench.plots import _plt
    plt = _plt()
    effects = [e for e in EFFECTS if e.scene in result.references]
    table = [r for r in result.table() if r["budget_kind"] == "time"]
    cols = 3
    fig, axes = plt.subplots(math.ceil(len(effects) / cols), cols, figsize=(15, 4.2 * math.ceil(len(effects) / cols)),
                             squeeze=False)
    methods = sorted({r["integrator"] for r in table})
    cmap = plt.get_cmap("tab20")
    for ax, e in zip(axes.flat, effects):
        for k, m in enumerate(methods):
            rs = sorted((r for r in table if r["scene"] == e.scene and r["integrator"] == m), key=lambda r: r["time"])
            if rs:
                ax.loglog([r["time"] for r in rs], [r["relmse"] for r in rs], "o-", color=cmap(k % 20), label=m,
                          ms=3)
        ref = result.references.get(e.scene)
        if ref is not None and ref.floor > 0:
            ax.axhline(ref.floor, color="gray", ls=":", lw=1, label="reference floor")
        ax.set_title(f"{e.label} ({e.scene})", fontsize=9)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("relMSE")
        ax.grid(True, which="both", alpha=0.3)
    for ax in list(axes.flat)[len(effects):]:
        ax.axis("off")
    handles, labels = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=min(9, len(labels)), fontsize=8)
    fig.suptitle("error against time per effect scene" + (f"  [{machine}]" if machine else ""), fontsize=10)
    fig.tight_layout(rect=(0, 0.06, 1, 0.97))
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def report(result, out_dir, prefix="18_summary", log=print):
    """Score ``result`` (a lecture18 bench run) and write the Markdown table and the figures."""
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    from raylab.bench.plots import machine_label
    sc = scores(result)
    machine = machine_label()
    md = markdown(sc, result)
    (out / f"{prefix}.md").write_text(f"Measured on {machine}.\n\n{md}\n")
    paths = [out / f"{prefix}.md", plot_table(sc, out / f"{prefix}.png", machine)]
    labels = sorted({k[2] for k in result.images}, key=lambda s: float(s.split("=")[1]))
    if labels:
        paths.append(plot_effect_grid(result, out / f"{prefix}_grid.png", sorted(sc["methods"]), labels[-1]))
    paths.append(plot_error_curves(result, out / f"{prefix}_error_vs_time.png", machine))
    log(md)
    return sc, paths
