"""Where a render's time goes: perf samples attributed to the compiled kernels, function by function.

Usage::

    python benchmarks/bench_profile.py                                  # pt-mis on cbox.xml
    python benchmarks/bench_profile.py --integrator bdpt --scene ../shared/scenes/caustic.xml
    python benchmarks/bench_profile.py --markdown figures/profile_pt_mis_cbox.md

perf cannot name JIT code by itself. This script renders once to load the kernels, reads the
symbol table of every loaded kernel's machine code (the ELF object Numba keeps for its cache),
writes ``/tmp/perf-<pid>.map`` with each function's run-time address (perf's convention for
JIT code), then attaches ``perf record`` to itself for the timed render only. The table gives
each function's share of the samples (its *self* time: what LLVM inlined into a function counts
as that function's), and the shares of the OpenMP runtime (a thread waiting in a ``prange``'s
barrier or spinning while the driver runs serial code), of Python (the driver) and of libm.

Needs Linux ``perf`` (``/proc/sys/kernel/perf_event_paranoid`` ≤ 2 for a process's own
threads). The kernel cache may be cold or warm: the object code is kept from the compile or
from the cache load.
"""
import argparse
import collections
import os
import re
import signal
import struct
import subprocess
import sys
import tempfile
import time

from numba.core import codegen as _codegen

_OBJECTS = {}
_set_compiled_object = _codegen.CPUCodeLibrary._set_compiled_object


def _keep_object(self, value):
    """Numba drops a library's object code once it is loaded; keep a reference for the map."""
    _OBJECTS[id(self)] = (self, value)
    _set_compiled_object(self, value)


_codegen.CPUCodeLibrary._set_compiled_object = _keep_object


def elf_functions(obj):
    """(name, section, offset, size) of every defined function symbol of an ELF64 object."""
    shoff, = struct.unpack_from("<Q", obj, 0x28)
    shentsize, shnum = struct.unpack_from("<HH", obj, 0x3A)
    secs = [struct.unpack_from("<IIQQQQIIQQ", obj, shoff + i * shentsize) for i in range(shnum)]
    out = []
    for sec in secs:
        if sec[1] != 2:                       # SHT_SYMTAB
            continue
        strtab = secs[sec[6]]
        for k in range(sec[5] // 24):
            name_at, info, _other, shndx, value, size = struct.unpack_from("<IBBHQQ", obj, sec[4] + k * 24)
            if info & 0xF != 2 or size == 0:  # STT_FUNC with a body
                continue
            a = strtab[4] + name_at
            out.append((obj[a:obj.index(b"\0", a)].decode(), shndx, value, size))
    return out


def demangle(name):
    """``_ZN6raylab5accel4wide9traverse4B...`` → ``raylab.accel.wide.traverse4`` (Numba's scheme)."""
    if name.startswith("__gufunc__"):
        return "prange loop body (gufunc)"
    m = re.match(r"_ZN((?:\d+[A-Za-z_][A-Za-z0-9_]*)+)", name)
    if not m:
        return name
    parts, s = [], m.group(1)
    while s and s[0].isdigit():
        n = re.match(r"\d+", s).group(0)
        parts.append(s[len(n):len(n) + int(n)])
        s = s[len(n) + int(n):]
    if parts and parts[0] == "cpython":
        return "(Python wrapper) " + ".".join(parts[1:])
    return ".".join(parts).replace("_3c", "<").replace("_3e", ">")


def _libraries():
    """(library, object code) of every kernel this process loaded from the cache (kept by
    ``_keep_object``) or compiled itself (Numba keeps those objects for the cache)."""
    import numba.core.registry
    libs = dict(_OBJECTS)
    for mod in [m for name, m in sys.modules.items() if name.startswith("raylab")]:
        for obj in list(vars(mod).values()):
            if isinstance(obj, numba.core.registry.CPUDispatcher):
                for cres in obj.overloads.values():
                    lib = cres.library
                    if id(lib) not in libs:
                        try:
                            libs[id(lib)] = (lib, lib._get_compiled_object())
                        except RuntimeError:
                            pass
    return libs.values()


def write_perf_map(path):
    """The perf map of every loaded kernel library; returns the number of symbols."""
    lines = []
    for lib, obj in _libraries():
        funcs = elf_functions(obj)
        base = {}
        for name, shndx, value, _size in funcs:
            if shndx not in base:
                try:
                    addr = lib.get_pointer_to_function(name)
                except Exception:
                    addr = 0
                if addr:
                    base[shndx] = addr - value
        lines += [f"{base[s] + v:x} {size:x} {name}" for name, s, v, size in funcs if s in base]
    with open(path, "w") as fh:
        fh.write("\n".join(lines) + "\n")
    return len(lines)


def profile(scene, integrator, spp, width, height, threads):
    """Per-function shares of the perf samples of one render: [(share, name)], total samples.
    ``integrator`` is a name or ``NAME:KEY=VALUE,…`` (``bdpt:light_fraction=0.25``)."""
    from raylab.render import render
    from bench_caustic_regions import parse_spec
    name, opts = parse_spec(integrator)
    kw = dict(integrator=name, width=width, height=height, threads=threads, progress=False, **opts)
    render(scene, spp=1, **kw)                              # compile or load every kernel
    n_symbols = write_perf_map(f"/tmp/perf-{os.getpid()}.map")
    with tempfile.TemporaryDirectory() as tmp:
        data = os.path.join(tmp, "perf.data")
        rec = subprocess.Popen(["perf", "record", "-q", "-F", "1999", "-p", str(os.getpid()), "-o", data],
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(0.5)                                     # perf attaches
        t = time.perf_counter()
        r = render(scene, spp=spp, seed=1, **kw)
        seconds = time.perf_counter() - t
        rec.send_signal(signal.SIGINT)
        rec.wait()
        out = subprocess.run(["perf", "script", "-i", data, "-F", "ip,sym,dso"], capture_output=True,
                             text=True).stdout
    counts = collections.Counter()
    for line in out.splitlines():
        parts = line.split(None, 1)
        if len(parts) < 2:
            continue
        rest = parts[1]
        dso = rest[rest.rfind("(") + 1:-1] if rest.endswith(")") else ""
        sym = rest[:rest.rfind("(")].strip() if "(" in rest else rest
        if "perf-" in dso and sym and not sym.startswith("[unknown]"):
            counts[demangle(sym)] += 1
        elif "libgomp" in dso or "omppool" in dso or "tbb" in dso:
            counts["(threading layer: waiting at a barrier or spinning)"] += 1
        elif "libpython" in dso:
            counts["(Python: the driver)"] += 1
        elif "libm" in os.path.basename(dso):
            counts["(libm: sin, cos, exp, log)"] += 1
        elif "perf-" in dso or dso == "[unknown]":
            counts["(JIT code outside the map)"] += 1
        else:
            counts[f"({os.path.basename(dso) or '?'})"] += 1
    total = sum(counts.values())
    rows = [(c / max(total, 1), name) for name, c in counts.most_common()]
    return rows, total, seconds, r, n_symbols


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default=os.path.join(os.path.dirname(__file__), "..", "..", "shared", "scenes",
                                                    "cbox.xml"))
    ap.add_argument("--scene-opt", action="append", default=[], metavar="KEY=INT",
                    help="an option of a built-in scene, e.g. subdivisions=8 for teapot-in-stadium "
                         "(1 310 720 triangles)")
    ap.add_argument("--integrator", default="pt-mis", help="NAME or NAME:KEY=VALUE,… (bdpt:light_fraction=0.25)")
    ap.add_argument("--spp", type=int, default=64)
    ap.add_argument("--width", type=int, default=256)
    ap.add_argument("--height", type=int, default=256)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--min-share", type=float, default=0.005, help="smallest row shown")
    ap.add_argument("--markdown", help="also write the table to this file")
    args = ap.parse_args(argv)
    scene = args.scene
    if args.scene_opt:
        from raylab.scene import load
        scene = load(scene, **{k: int(v) for k, v in (o.split("=", 1) for o in args.scene_opt)})
    rows, total, seconds, r, n_symbols = profile(scene, args.integrator, args.spp, args.width, args.height,
                                                 args.threads)
    name = os.path.basename(args.scene) + "".join(f", {o}" for o in args.scene_opt)
    lines = [f"# Where `{args.integrator}`'s time goes: `{name}`, "
             f"{args.width}×{args.height}, {args.spp} spp, {r.settings['threads']} threads", "",
             f"{total} perf samples at 1999 Hz over {seconds:.2f} s ({r.samples / seconds / 1e6:.2f} M samples/s, "
             f"{r.rays / max(r.samples, 1):.2f} rays per sample); {n_symbols} JIT symbols mapped. Self time: what "
             "LLVM inlined into a function counts as that function's.", "",
             "| share | function |", "|---:|---|"]
    lines += [f"| {100 * s:.1f} % | `{name}` |" for s, name in rows if s >= args.min_share]
    text = "\n".join(lines) + "\n"
    print(text)
    if args.markdown:
        with open(args.markdown, "w") as fh:
            fh.write(text)


if __name__ == "__main__":
    sys.exit(main())
