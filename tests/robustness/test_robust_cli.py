"""Bad command-line arguments of every subcommand: one error line naming the argument (or the file)
and what was expected, exit status 2 for argument syntax and 1 for a value found wrong later, no
traceback, no usage block, and no output created or changed. Everything fails before rendering."""
import re

import pytest

from robust_helpers import assert_cli_fails, run_cli

ARG = r"(expected|must|unknown|invalid|not allowed|required|choose from|has no option)"

# (argument, bad values, exit status): each value is one case of `raylab render cornell -o OUT ARG VALUE`
RENDER_ARGS = [
    ("--spp", ["0", "-1", "abc", "1.5", ""], 2),
    ("--time", ["0", "-1", "nan", "inf", "abc"], 2),
    ("--rel-error", ["0", "-0.1", "nan", "inf", "abc"], 2),
    ("--seed", ["-1", "abc", "1e3"], 2),
    ("--threads", ["0", "-1", "abc"], 2),
    ("--width", ["0", "-5", "abc", "2.5"], 2),
    ("--height", ["0", "-1", "abc"], 2),
    ("--max-depth", ["0", "-2", "abc"], 2),
    ("--rr-depth", ["0", "-1", "abc"], 2),
    ("--opt", ["novalue", "=1", " =2"], 2),
    ("--threads", ["9999"], 1),
    ("--sampler", ["bogus", ""], 1),
    ("--integrator", ["bogus", ""], 1),
    ("--opt", ["no_such_option=1"], 1),
    ("--width", ["100000"], 1),
    ("--width", ["1000000000"], 1),
]
RENDER_CASES = [pytest.param(a, v, st, id=f"{a}={v!r}") for a, vals, st in RENDER_ARGS for v in vals]


@pytest.mark.parametrize("arg, value, status", RENDER_CASES)
def test_bad_render_argument(arg, value, status, outdir):
    line = assert_cli_fails(["render", "cornell", "-o", outdir / "new.png", f"{arg}={value}", "--spp" if arg not in
                             ("--spp", "--time", "--rel-error") else "--seed", "1"], outdir, status=status)
    if status == 2:
        assert arg in line and "usage:" not in line
    assert re.search(ARG + "|film needs about", line), line


def test_huge_width_says_how_much_memory(outdir):
    line = assert_cli_fails(["render", "cornell", "-o", outdir / "new.png", "--width", "100000"], outdir, status=1,
                            expect=r"cornell: a 100000x100000 film needs about 2\.1 TiB")
    assert "width/height override" in line


def test_integrator_state_beyond_memory(outdir):
    """An integrator whose own buffers cannot be allocated (here lt's splat chunks for 10¹³ light
    paths a pass) fails with one line naming the integrator and its options, no output written."""
    line = assert_cli_fails(["render", "cornell", "-o", outdir / "new.png", "--integrator", "lt", "--width", "8",
                             "--height", "8", "--spp", "1", "-q", "--opt", "light_paths=10000000000000"], outdir,
                            status=1,
                            expect=r"lt: out of memory .*light_paths=10000000000000.*expected smaller options")
    assert "8x8 film" in line


def test_adaptive_with_an_iterative_integrator(outdir):
    assert_cli_fails(["render", "cornell", "-o", outdir / "new.png", "--integrator", "bdpt", "--adaptive"], outdir,
                     status=1, expect="adaptive sampling needs a per-pixel integrator")


def test_two_stopping_rules(outdir):
    assert_cli_fails(["render", "cornell", "-o", outdir / "new.png", "--spp", "2", "--time", "1"], outdir, status=2,
                     expect="not allowed with")


OUTPUT_CASES = {
    "missing-folder": ("{d}/missing/new.png", r"folder .*missing' does not exist"),
    "jpg": ("{d}/new.jpg", r"unknown image format '\.jpg'; expected one of"),
    "no-suffix": ("{d}/new", r"unknown image format '\(no suffix\)'"),
    "directory.png": ("{d}/dir.png", r"it is a directory; expected a file name"),
    "parent-is-a-file": ("{d}/old.png/new.png", r"folder .*old\.png' is not a folder"),
    "proc": ("/proc/raylab-new.png", r"cannot create a file in '/proc'"),
}


@pytest.mark.parametrize("case", list(OUTPUT_CASES))
def test_unwritable_output_is_refused_before_rendering(case, outdir):
    if case == "directory.png":
        (outdir / "dir.png").mkdir()
    path, expect = OUTPUT_CASES[case]
    assert_cli_fails(["render", "cornell", "-o", path.format(d=outdir), "--spp", "1"], outdir, status=1, expect=expect)


@pytest.mark.parametrize("other", ["{d}/old.png", "{d}/./old.png", "{d}/../out/old.png"])
def test_stderr_out_naming_the_output_is_refused(other, outdir):
    assert_cli_fails(["render", "cornell", "-o", outdir / "old.png", "--stderr-out", other.format(d=outdir),
                      "--spp", "1"], outdir, status=1, expect="names the same file as -o")


def test_stderr_out_with_a_bad_suffix(outdir):
    assert_cli_fails(["render", "cornell", "-o", outdir / "new.png", "--stderr-out", outdir / "se.txt",
                      "--spp", "1"], outdir, status=1, expect=r"stderr image .*unknown image format '\.txt'")


@pytest.mark.parametrize("argv, expect", [
    (["render", "cornell"], "required: -o"),
    (["render", "no-such-builtin", "-o", "{d}/new.png"], "unknown scene 'no-such-builtin'"),
    (["render", "{d}/gone.xml", "-o", "{d}/new.png"], "gone.xml: scene file not found"),
    (["info", "{d}/gone.xml"], "gone.xml: scene file not found"),
    (["info", "no-such-builtin"], "unknown scene"),
    (["frobnicate"], "invalid choice: 'frobnicate'"),
    (["render", "cornell", "-o", "{d}/new.png", "--frobnicate"], "unrecognized arguments: --frobnicate"),
])
def test_bad_commands_and_scenes(argv, expect, outdir):
    assert_cli_fails([a.format(d=outdir) for a in argv], outdir, expect=expect)


# ---- the benchmark commands ------------------------------------------------------------------------

BENCH_ARGS = [
    ("bench-accel", "--reps", ["0", "-1", "abc"]),
    ("bench-accel", "--sizes", ["0", "abc"]),
    ("bench-accel", "--width", ["0"]),
    ("bench-accel", "--rays", ["-1"]),
    ("bench-accel", "--threads", ["0"]),
    ("bench-accel", "--max-leaf", ["0"]),
    ("bench-knn", "--k", ["0", "x"]),
    ("bench-knn", "--points", ["0"]),
    ("bench-knn", "--queries", ["abc"]),
    ("bench-knn", "--reps", ["0"]),
    ("bench-knn", "--seed", ["-1"]),
    ("bench-knn", "--scene", ["bogus"]),
    ("bench-knn", "--photon-pass", ["-5"]),
    ("bench-ic", "--size", ["0", "x"]),
    ("bench-ic", "--queries", ["0"]),
    ("bench-ic", "--target", ["0", "-1", "nan"]),
    ("bench-ic", "--seed", ["-1"]),
    ("bench", "--spp", ["0", "abc"]),
    ("bench", "--time", ["-1", "nan"]),
    ("bench", "--seeds", ["0"]),
    ("bench", "--scale", ["0"]),
    ("bench", "--threads", ["0"]),
    ("bench", "--suite", ["bogus"]),
]
BENCH_CASES = [pytest.param(c, a, v, id=f"{c} {a}={v}") for c, a, vals in BENCH_ARGS for v in vals]


@pytest.mark.parametrize("command, arg, value", BENCH_CASES)
def test_bad_benchmark_argument(command, arg, value, outdir):
    line = assert_cli_fails([command, arg, value, "--json" if command != "bench" else "--out",
                             outdir / "new.json"], outdir, status=2, names=[arg], expect=ARG)
    assert line.startswith(f"raylab {command}: error:") and "usage:" not in line


@pytest.mark.parametrize("command", ["bench-accel", "bench-knn", "bench-ic"])
def test_benchmark_unknown_option_is_one_line(command, outdir):
    assert_cli_fails([command, "--bogus"], outdir, status=2, expect="unrecognized arguments: --bogus")


def test_benchmark_help_exits_zero():
    code, out, err = run_cli(["bench-accel", "--help"])
    assert code == 0 and "--reps" in out and err == ""
