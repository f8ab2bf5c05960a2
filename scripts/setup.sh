#!/usr/bin/env bash
# SPDX-License-Identifier: LGPL-2.1-or-later
# Set-up for a fresh Debian 12 machine, idempotent and quick when all is there:
# FreeCAD, CalculiX, the build tools and test tools from apt, OpenMesh for FreeCAD's Python,
# the C kernels built, the workbench linked into FreeCAD's Mod folder, the CLI launcher.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
PY=/usr/bin/python3
SUDO=""
if [ "$(id -u)" != 0 ]; then SUDO=sudo; fi

APT_PKGS="freecad calculix-ccx xvfb xauth gcc g++ make cmake python3-dev python3-pip
  python3-numpy python3-scipy python3-matplotlib python3-pytest python3-hypothesis"
missing=""
for p in $APT_PKGS; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
if [ -n "$missing" ]; then
  echo "setup: installing from apt:$missing"
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends $missing
fi

if ! $PY -c "import openmesh" 2>/dev/null; then
  echo "setup: building OpenMesh for FreeCAD's Python (about two minutes)"
  $SUDO $PY -m pip install --break-system-packages --no-input -q openmesh
fi

echo "setup: building the C kernels"
(cd "$here" && $PY -m freecad_fuzzymesh.core.native >/dev/null)

moddir="${FREECAD_USER_MOD:-$HOME/.local/share/FreeCAD/Mod}"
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
echo "setup: ready"
