#!/usr/bin/env bash
# SPDX-License-Identifier: LGPL-2.1-or-later
# Set-up for a fresh Debian 12 (FreeCAD 0.20) or Debian 13 and newer (FreeCAD 1.x) machine,
# idempotent and quick when all is there: FreeCAD, CalculiX, the build tools and test tools from
# apt, OpenMesh for FreeCAD's Python, the C kernels built, the workbench linked into FreeCAD's
# Mod folder, the CLI launcher.
#
# CalculiX comes from the distribution where it has it (calculix-ccx in Debian 12 and in
# unstable).  Debian 13 has none: then Debian 12's calculix-ccx and libspooles2.2 packages are
# fetched from Debian's archive with apt, unpacked into /opt/fuzzymesh/ccx-debian12 and run by a
# `ccx` launcher in /usr/local/bin on this Debian's own BLAS, LAPACK, ARPACK, gfortran and
# OpenMPI libraries (libmpi.so.40 in both).
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
PY=/usr/bin/python3
SUDO=""
if [ "$(id -u)" != 0 ]; then SUDO=sudo; fi
MIRROR=${DEBIAN_MIRROR:-http://deb.debian.org/debian}
apt_updated=""

apt_install() {   # apt_install PKG...: install those not installed yet
  local missing="" p
  for p in "$@"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
  done
  [ -n "$missing" ] || return 0
  echo "setup: installing from apt:$missing"
  if [ -z "$apt_updated" ]; then $SUDO apt-get update -q; apt_updated=1; fi
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends $missing
}

has_candidate() {   # has_candidate PKG: this Debian's archive carries PKG
  local c
  if [ -z "$apt_updated" ] && ! apt-cache show "$1" >/dev/null 2>&1; then
    $SUDO apt-get update -q; apt_updated=1
  fi
  # read all of apt-cache's output (an early-exiting grep -q would fail the pipe: pipefail)
  c=$(apt-cache policy "$1" 2>/dev/null | sed -n 's/^ *Candidate: *//p')
  [ -n "$c" ] && [ "$c" != "(none)" ]
}

apt_install freecad xvfb xauth gcc g++ make cmake python3-dev python3-pip \
  python3-numpy python3-scipy python3-matplotlib python3-pytest python3-hypothesis
# FreeCAD 1.1's FEM workbench does not start without VTK's Python modules, which Debian's
# freecad package recommends there (recommends are not installed here)
if apt-cache show freecad 2>/dev/null | sed -n 's/^Recommends: //p' | grep -w "python3-vtk9" >/dev/null; then
  apt_install python3-vtk9
fi

# ---------------------------------------------------------------------------- CalculiX
CCX_DIR=/opt/fuzzymesh/ccx-debian12
ccx_from_debian12() {
  local arch tmp o f lib
  arch=$(dpkg --print-architecture)
  echo "setup: this Debian has no calculix-ccx package; using Debian 12's calculix-ccx 2.20"
  # the libraries ccx and libspooles need, from this Debian (ARPACK is libarpack2t64 since 13)
  if has_candidate libarpack2t64; then apt_install libarpack2t64; else apt_install libarpack2; fi
  # OpenBLAS as BLAS/LAPACK, as Debian 12's calculix-ccx has it there
  apt_install libblas3 liblapack3 libopenblas0-pthread libgfortran5 libopenmpi40
  tmp=$(mktemp -d)
  mkdir -p "$tmp/lists/partial" "$tmp/cache/archives/partial"
  echo "deb $MIRROR bookworm main" > "$tmp/sources.list"
  o=(-o "Dir::Etc::SourceList=$tmp/sources.list" -o Dir::Etc::SourceParts=-
     -o "Dir::State::Lists=$tmp/lists" -o "Dir::Cache=$tmp/cache"
     -o Acquire::Check-Valid-Until=false -o APT::Sandbox::User=root -o "APT::Architecture=$arch")
  apt-get "${o[@]}" update -q >/dev/null
  (cd "$tmp" && apt-get "${o[@]}" download -q calculix-ccx libspooles2.2)
  $SUDO rm -rf "$CCX_DIR"
  $SUDO mkdir -p "$CCX_DIR"
  for f in "$tmp"/*.deb; do
    $SUDO dpkg-deb -x "$f" "$CCX_DIR"
    echo "setup:   unpacked $(basename "$f") into $CCX_DIR"
  done
  rm -rf "$tmp"
  lib="$CCX_DIR/usr/lib/$(gcc -print-multiarch 2>/dev/null || echo x86_64-linux-gnu)"
  printf '#!/bin/sh\n# CalculiX from Debian 12 packages, set up by FuzzyMesh scripts/setup.sh\nLD_LIBRARY_PATH=%s${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH} exec %s "$@"\n' \
    "$lib" "$CCX_DIR/usr/bin/ccx" | $SUDO tee /usr/local/bin/ccx >/dev/null
  $SUDO chmod +x /usr/local/bin/ccx
  if LD_LIBRARY_PATH="$lib" ldd "$CCX_DIR/usr/bin/ccx" | grep "not found" >&2; then
    echo "setup: Debian 12's ccx misses the libraries above on this Debian" >&2
    exit 1
  fi
  echo "setup: /usr/local/bin/ccx runs $CCX_DIR/usr/bin/ccx with this Debian's libraries"
}

if command -v ccx >/dev/null 2>&1; then
  :
elif has_candidate calculix-ccx; then
  apt_install calculix-ccx
else
  ccx_from_debian12
fi
ccx_version=$(ccx -v 2>&1 | grep -o "Version [0-9.]*" | head -1 || true)
if [ -z "$ccx_version" ]; then
  echo "setup: ccx ($(command -v ccx)) does not run: $(ccx -v 2>&1 | head -3)" >&2
  exit 1
fi

if ! $PY -c "import openmesh" 2>/dev/null; then
  echo "setup: building OpenMesh for FreeCAD's Python (about two minutes)"
  # CMake 4 (Debian unstable) builds OpenMesh's old CMakeLists only with this policy floor
  $SUDO env CMAKE_POLICY_VERSION_MINIMUM=3.5 $PY -m pip install --break-system-packages --no-input -q openmesh
fi

echo "setup: building the C kernels"
(cd "$here" && $PY -m freecad_fuzzymesh.core.native >/dev/null)

# FreeCAD's own user Mod folder (it may differ between versions), unless FREECAD_USER_MOD says
moddir="${FREECAD_USER_MOD:-$(cd "$here" && $PY -c 'from freecad_fuzzymesh import compat, freecad_env
freecad_env.ensure()
print(compat.user_mod_dir())' 2>/dev/null | tail -1)}"
[ -n "$moddir" ] || moddir="$HOME/.local/share/FreeCAD/Mod"
mkdir -p "$moddir"
if [ "$(readlink -f "$moddir/FuzzyMesh" 2>/dev/null)" != "$here" ]; then
  rm -rf "$moddir/FuzzyMesh"
  ln -s "$here" "$moddir/FuzzyMesh"
  echo "setup: linked $moddir/FuzzyMesh -> $here"
fi

bindir=/usr/local/bin
[ -w "$bindir" ] || bindir="$HOME/.local/bin"
mkdir -p "$bindir"
launcher="$bindir/fuzzymesh"
want="#!/bin/sh
exec $PY -c 'import sys; sys.path.insert(0, \"$here\"); from freecad_fuzzymesh.cli import main; sys.exit(main())' \"\$@\""
if [ ! -f "$launcher" ] || [ "$(cat "$launcher")" != "$want" ]; then
  printf '%s\n' "$want" > "$launcher"
  chmod +x "$launcher"
fi
echo "setup: ready (FreeCAD $(cd "$here" && $PY -c 'from freecad_fuzzymesh import compat, freecad_env
freecad_env.ensure()
print(".".join(map(str, compat.freecad_version())))' 2>/dev/null | tail -1), CalculiX ${ccx_version#Version })"
