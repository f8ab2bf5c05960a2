#!/usr/bin/env bash
# SPDX-License-Identifier: LGPL-2.1-or-later
# The FreeCAD 1.x test line: a Debian chroot with FreeCAD 1.x, built once and cached, the
# working tree copied in, and a make target (default: test) run there by the same set-up
# (scripts/setup.sh) that a user runs on that Debian.
#
#   FREECAD_SUITE   Debian suite of the chroot: trixie (Debian 13, FreeCAD 1.0; the default)
#                   or unstable (sid, the newest FreeCAD Debian has)
#   FUZZYMESH_CACHE where the chroots live (default ~/.cache/fuzzymesh)
#   DEBIAN_MIRROR   default http://deb.debian.org/debian
#
# Usage: scripts/freecad1.sh [make target ...]     (run as root: debootstrap and chroot)
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
suite=${FREECAD_SUITE:-trixie}
case "$suite" in
  trixie|13|stable) suite=trixie ;;
  unstable|sid) suite=sid ;;
  *) echo "freecad1: FREECAD_SUITE=$suite is not supported: use trixie (the default) or unstable" >&2
     exit 2 ;;
esac
cache=${FUZZYMESH_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/fuzzymesh}
root="$cache/chroot-$suite"
mirror=${DEBIAN_MIRROR:-http://deb.debian.org/debian}
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(test)

if [ "$(id -u)" != 0 ]; then
  echo "freecad1: building and entering the chroot needs root (debootstrap, chroot, mount)" >&2
  exit 2
fi

ensure_host_tool() {
  command -v "$1" >/dev/null && return 0
  echo "freecad1: installing $2 from apt"
  apt-get update -q
  DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "$2"
}

build_chroot() {
  ensure_host_tool debootstrap debootstrap
  local t0 tmp
  t0=$(date +%s)
  tmp="$root.partial"
  rm -rf "$tmp"
  mkdir -p "$cache"
  echo "freecad1: building a Debian $suite chroot in $root (once; about 3 GB)"
  debootstrap --variant=minbase --include=ca-certificates,make "$suite" "$tmp" "$mirror"
  # no daemons started by package scripts inside the chroot
  printf '#!/bin/sh\nexit 101\n' > "$tmp/usr/sbin/policy-rc.d"
  chmod +x "$tmp/usr/sbin/policy-rc.d"
  # a suite's Release file may be past its Valid-Until on a mirror that lags or a clock that
  # runs ahead; apt still checks the signatures
  echo 'Acquire::Check-Valid-Until "false";' > "$tmp/etc/apt/apt.conf.d/99fuzzymesh"
  echo "$suite $(date -u +%Y-%m-%dT%H:%M:%SZ)" > "$tmp/.fuzzymesh-chroot"
  mv "$tmp" "$root"
  echo "freecad1: chroot base built in $(( $(date +%s) - t0 )) s"
}

# one run at a time per chroot (a second one waits): they share its /work and its Mod folder
mkdir -p "$cache"
exec 9>"$root.lock"
if ! flock -n 9; then
  echo "freecad1: waiting for another run in $root"
  flock 9
fi

[ -f "$root/.fuzzymesh-chroot" ] || build_chroot

# The working tree (not only what is committed), without build products, copied afresh.
dest="$root/work/fuzzymesh"
rm -rf "$dest"
mkdir -p "$dest"
tar -C "$here" --exclude=./.git --exclude=./out --exclude='./freecad_fuzzymesh/core/native/_build' \
    --exclude='__pycache__' --exclude='.pytest_cache' --exclude='.hypothesis' -cf - . \
  | tar -C "$dest" -xf -
# the STEP corpus, where this machine has one (CI has it beside the repository), so that the
# tests that read it find it inside the chroot too
# (found as the tests find it: $FUZZYMESH_CORPUS, ../shared/corpus/step beside the
# repository, /work/shared/corpus/step)
corpus=${FUZZYMESH_CORPUS:-$here/../shared/corpus/step}
if [ -z "${FUZZYMESH_CORPUS:-}" ] && [ ! -d "$corpus" ]; then corpus=/work/shared/corpus/step; fi
rm -rf "$root/work/corpus"
if [ -d "$corpus" ]; then
  mkdir -p "$root/work/corpus"
  cp -a "$corpus/." "$root/work/corpus/"
fi
cp -L /etc/resolv.conf "$root/etc/resolv.conf" 2>/dev/null || true
# the certificate authorities this machine trusts beyond Debian's (a proxy's, say), so that
# pip inside the chroot reaches PyPI as it does outside
if compgen -G "/usr/local/share/ca-certificates/*.crt" >/dev/null; then
  mkdir -p "$root/usr/local/share/ca-certificates"
  cp /usr/local/share/ca-certificates/*.crt "$root/usr/local/share/ca-certificates/"
  chroot "$root" update-ca-certificates >/dev/null 2>&1 || true
fi

# A private mount namespace: /proc, /sys, /dev inside the chroot vanish with the process.
inner="cd /work/fuzzymesh && make ${targets[*]}"
exec unshare --mount --propagation private bash -c '
  set -e
  r="$1"; shift
  mount -t proc proc "$r/proc"
  mount -t sysfs sys "$r/sys"
  mount --rbind /dev "$r/dev"
  mount -t tmpfs tmpfs "$r/tmp"
  corpus_env=""
  [ -d "$r/work/corpus" ] && corpus_env="FUZZYMESH_CORPUS=/work/corpus"
  exec chroot "$r" /usr/bin/env -i HOME=/root LANG=C.UTF-8 TERM=dumb CI="${CI:-}" $corpus_env \
      PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
      bash -c "$1"
' freecad1 "$root" "$inner"
