# SPDX-License-Identifier: LGPL-2.1-or-later
"""The Delaunay kernel built with AddressSanitizer and UndefinedBehaviorSanitizer and run on
the degenerate inputs of issue 3 (and a few ordinary ones): any sanitizer report fails.

The sanitized library is built into a temporary folder (FUZZYMESH_BUILD_DIR) with
FUZZYMESH_CFLAGS, and driven from a fresh Python process that preloads libasan (ASan must
come first in a process that was not linked with it).  UBSan is made fatal
(-fno-sanitize-recover), ASan's leak check is off because the Python interpreter itself
keeps memory until exit.
"""
import os
import shutil
import subprocess
import sys
import textwrap

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
FLAGS = "-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined -g"

DRIVER = textwrap.dedent(r"""
    import itertools, sys
    import numpy as np
    sys.path.insert(0, %(root)r)
    from freecad_fuzzymesh.core import delaunay as D
    from freecad_fuzzymesh.errors import InputError, MemoryLimitError

    rng = np.random.default_rng(0)
    def lattice(k, d):
        g = np.arange(float(k))
        return np.stack(np.meshgrid(*([g] * d), indexing="ij"), -1).reshape(-1, d)
    sph = np.array([p for p in itertools.product(range(-9, 10), repeat=3)
                    if p[0]**2 + p[1]**2 + p[2]**2 == 81] + [(0, 0, 0)], float)
    circ = np.array([p for p in itertools.product(range(-25, 26), repeat=2)
                     if p[0]**2 + p[1]**2 == 625] + [(0, 0)], float)
    flat = rng.random((300, 3)); flat[:, 2] = 0
    thin = rng.random((2000, 3)); thin[:, 2] *= 1e-12
    line2 = np.c_[np.arange(50.0), np.arange(50.0) * 0.5]
    thin2 = rng.random((2000, 2)); thin2[:, 1] *= 1e-12
    base = rng.random((500, 3))
    dups = np.concatenate([base, base[:200], base[:3]])
    sets3 = [np.zeros((0, 3)), np.zeros((1, 3)), np.zeros((3, 3)), np.ones((50, 3)), flat,
             np.outer(rng.random(100), [1.0, 2.0, 4.0]), lattice(8, 3), sph, thin, dups,
             rng.random((6000, 3))]
    sets2 = [np.zeros((0, 2)), np.zeros((2, 2)), np.ones((20, 2)), line2, lattice(30, 2), circ,
             thin2, dups[:, :2], rng.random((6000, 2))]
    n = 0
    for scale in (1.0, 1e9, 1e-9):
        for p in sets3:
            t = D.Delaunay3D(p * scale)
            t.tetrahedra(); t.neighbors(); t.duplicates()
            assert t.check() == {"links": 0, "orientation": 0, "delaunay": 0, "hull": 0}, t.check()
            D.delaunay_3d(p * scale, return_duplicates=True)
            n += 1
        for p in sets2:
            t = D.Delaunay2D(p * scale)
            t.triangles(); t.neighbors(); t.duplicates()
            assert t.check() == {"links": 0, "orientation": 0, "delaunay": 0, "hull": 0}, t.check()
            D.delaunay_2d(p * scale, return_duplicates=True)
            n += 1
    # incremental: start degenerate, become full-dimensional, then keep inserting
    t = D.Delaunay3D(flat)
    t.insert([[0.5, 0.5, 1.0]]); t.insert(rng.random((3000, 3))); t.insert(sph)
    assert t.check()["delaunay"] == 0
    t2 = D.Delaunay2D(line2); t2.insert([[1.0, 3.0]]); t2.insert(rng.random((3000, 2)))
    assert t2.check()["delaunay"] == 0
    # errors: non-finite input, memory cap
    for bad in (np.nan, np.inf):
        q = rng.random((10, 3)); q[3, 0] = bad
        try:
            D.delaunay_3d(q); raise SystemExit("no InputError")
        except InputError:
            pass
    import os
    os.environ["FUZZYMESH_MEMORY_CAP_MB"] = "4"
    for f, d in ((D.delaunay_3d, 3), (D.delaunay_2d, 2)):
        try:
            f(rng.random((200000, d))); raise SystemExit("no MemoryLimitError")
        except MemoryLimitError:
            pass
    t = D.Delaunay3D(rng.random((1000, 3)))
    try:
        t.insert(rng.random((200000, 3)))
    except MemoryLimitError:
        pass
    assert t.check()["links"] == 0
    print("SANITIZED-RUN-OK", n)
""")


def _asan_runtime():
    cc = shutil.which("gcc")
    if not cc:
        return None
    path = subprocess.run([cc, "-print-file-name=libasan.so"], capture_output=True,
                          text=True).stdout.strip()
    return path if path and os.path.isabs(path) and os.path.exists(path) else None


@pytest.mark.skipif(_asan_runtime() is None, reason="gcc with libasan is needed")
def test_kernel_under_asan_and_ubsan(tmp_path):
    env = dict(os.environ)
    env.update({
        "FUZZYMESH_CC": shutil.which("gcc"),
        "FUZZYMESH_CFLAGS": FLAGS,
        "FUZZYMESH_BUILD_DIR": str(tmp_path / "build"),
        "LD_PRELOAD": _asan_runtime(),
        "ASAN_OPTIONS": "detect_leaks=0:abort_on_error=0:halt_on_error=1",
        "UBSAN_OPTIONS": "print_stacktrace=1:halt_on_error=1",
        "PYTHONHASHSEED": "0",
    })
    env.pop("FUZZYMESH_MEMORY_CAP_MB", None)
    res = subprocess.run([sys.executable, "-c", DRIVER % {"root": ROOT}], env=env,
                         capture_output=True, text=True, timeout=900)
    report = res.stdout[-3000:] + "\n" + res.stderr[-6000:]
    assert os.listdir(str(tmp_path / "build")), "the sanitized kernel was not built"
    for marker in ("AddressSanitizer", "runtime error", "UndefinedBehaviorSanitizer",
                   "LeakSanitizer"):
        assert marker not in res.stderr, report
    assert res.returncode == 0, report
    assert "SANITIZED-RUN-OK" in res.stdout, report
