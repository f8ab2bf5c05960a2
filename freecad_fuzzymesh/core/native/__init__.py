# SPDX-License-Identifier: LGPL-2.1-or-later
"""Build-on-demand loader of the C kernels.

Each kernel is one C file ``<name>.c`` in this folder (it may ``#include`` local headers
``fm_*.h``).  :func:`load` compiles it with the system compiler into
``_build/libfm_<name>.so`` when the library is missing or older than any of its sources,
and returns a :class:`ctypes.CDLL`.  One build serves any Python, FreeCAD's included, since
the kernels speak a plain C ABI: integer status codes, caller-owned arrays, no exit(), no
abort(), no mutable globals.

Environment:
  FUZZYMESH_CC         compiler (default: cc, then gcc, then clang)
  FUZZYMESH_CFLAGS     extra flags, e.g. "-fsanitize=address,undefined" for a test build
  FUZZYMESH_BUILD_DIR  where the libraries go (default: ``_build`` beside the sources)
"""
import ctypes
import os
import shutil
import subprocess
import threading
import zlib

import numpy as np

from ...errors import MemoryLimitError, NativeError

HERE = os.path.dirname(os.path.abspath(__file__))
BASE_CFLAGS = ["-O3", "-std=c99", "-fPIC", "-shared", "-Wall", "-Wextra",
               "-fno-strict-aliasing", "-fno-fast-math", "-ffp-contract=off"]

# status codes shared by every kernel (see fm_common.h)
FM_OK = 0
FM_ERR_ARG = 1
FM_ERR_NOMEM = 2
FM_ERR_LIMIT = 3
FM_ERR_INTERNAL = 4
FM_ERR_CANCEL = 5

_lock = threading.Lock()
_cache = {}


def build_dir():
    return os.environ.get("FUZZYMESH_BUILD_DIR") or os.path.join(HERE, "_build")


def compiler():
    cc = os.environ.get("FUZZYMESH_CC")
    if cc:
        return cc
    for name in ("cc", "gcc", "clang"):
        path = shutil.which(name)
        if path:
            return path
    raise NativeError(
        "FuzzyMesh needs a C compiler to build its kernels, and none was found. "
        "Install one (Debian/Ubuntu: 'sudo apt-get install gcc'; Fedora: 'sudo dnf install gcc'), "
        "or set FUZZYMESH_CC to its path.")


def _sources(name):
    main = os.path.join(HERE, name + ".c")
    if not os.path.exists(main):
        raise NativeError("no C source for kernel %r (%s)" % (name, main))
    headers = [os.path.join(HERE, f) for f in os.listdir(HERE) if f.endswith(".h")]
    return main, [main] + headers


def library_path(name):
    flags = os.environ.get("FUZZYMESH_CFLAGS", "").strip()
    suffix = "" if not flags else "_" + format(zlib.crc32(flags.encode()), "08x")
    return os.path.join(build_dir(), "libfm_%s%s.so" % (name, suffix))


def build(name, force=False):
    """Compile kernel *name* if its library is missing or stale; return the library path."""
    main, deps = _sources(name)
    lib = library_path(name)
    if not force and os.path.exists(lib):
        t_lib = os.path.getmtime(lib)
        if all(os.path.getmtime(d) <= t_lib for d in deps):
            return lib
    os.makedirs(os.path.dirname(lib), exist_ok=True)
    extra = os.environ.get("FUZZYMESH_CFLAGS", "").split()
    tmp = "%s.%d.tmp" % (lib, os.getpid())
    cmd = [compiler()] + BASE_CFLAGS + extra + ["-I", HERE, main, "-o", tmp, "-lm"]
    try:
        res = subprocess.run(cmd, capture_output=True, text=True)
    except OSError as exc:
        raise NativeError("could not run the C compiler %r: %s" % (cmd[0], exc)) from exc
    if res.returncode != 0:
        raise NativeError("building the %s kernel failed:\n%s\n%s" % (name, " ".join(cmd), res.stderr))
    os.replace(tmp, lib)
    return lib


def load(name):
    """Return the ctypes library of kernel *name*, building it first when needed."""
    key = (name, os.environ.get("FUZZYMESH_CFLAGS", ""), build_dir())
    with _lock:
        lib = _cache.get(key)
        if lib is None:
            lib = ctypes.CDLL(build(name))
            _cache[key] = lib
        return lib


def check(status, what, lib=None):
    """Raise the FuzzyMesh error that matches a kernel status code."""
    if status == FM_OK:
        return
    if status in (FM_ERR_NOMEM, FM_ERR_LIMIT):
        raise MemoryLimitError(
            "%s: the request exceeds the memory cap of the C kernel; use a coarser spacing or "
            "fewer nodes, or raise FUZZYMESH_MEMORY_CAP_MB" % what)
    msg = {FM_ERR_ARG: "invalid arguments", FM_ERR_INTERNAL: "internal inconsistency",
           FM_ERR_CANCEL: "cancelled"}.get(status, "status %d" % status)
    raise NativeError("%s failed in the C kernel: %s" % (what, msg))


def memory_cap_bytes():
    """Upper bound for one kernel call's allocations (FUZZYMESH_MEMORY_CAP_MB, default 8 GiB)."""
    mb = os.environ.get("FUZZYMESH_MEMORY_CAP_MB")
    return int(float(mb) * (1 << 20)) if mb else 8 << 30


def as_f64(a, cols=None):
    a = np.ascontiguousarray(a, dtype=np.float64)
    if cols is not None and (a.ndim != 2 or a.shape[1] != cols):
        raise ValueError("expected an (N, %d) array, got shape %s" % (cols, a.shape))
    return a


def as_i32(a, cols=None):
    a = np.ascontiguousarray(a, dtype=np.int32)
    if cols is not None and (a.ndim != 2 or a.shape[1] != cols):
        raise ValueError("expected an (N, %d) array, got shape %s" % (cols, a.shape))
    return a


def ptr(a, ctype):
    return a.ctypes.data_as(ctypes.POINTER(ctype))


def kernel_names():
    return sorted(f[:-2] for f in os.listdir(HERE) if f.endswith(".c"))


def build_all(force=False):
    return [build(n, force=force) for n in kernel_names()]


if __name__ == "__main__":
    for path in build_all():
        print(path)
