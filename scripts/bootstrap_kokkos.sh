#!/usr/bin/env bash
# Builds Kokkos for polydem when CMake finds no installed one (a user's own Kokkos comes first:
# -DKokkos_ROOT=...) and installs it.
#   scripts/bootstrap_kokkos.sh BACKEND INSTALL_PREFIX      BACKEND = openmp | cuda
# The source, in this order:
#   1. the Kokkos 4.6.01 release tarball: POLYDEM_KOKKOS_TARBALL (a local copy), else one cached
#      in .deps/download/, else downloaded from GitHub (curl, 5 s to connect, 60 s in all); built
#      with Kokkos_ENABLE_DEPRECATED_CODE_4=OFF, so that polydem keeps compiling without what
#      Kokkos 5 removes. Not for BACKEND=cuda: Kokkos 4.6.01 does not compile with CUDA 13
#      (README, "Building by hand").
#   2. Kokkos 3.4.01 from Debian's trilinos 13.2.0 source package (apt-get source), with the
#      patches in cmake/kokkos-patches/ (CUDA 13, HOPPER90).
# POLYDEM_KOKKOS_SOURCE = auto (default: 1, else 2) | release (1 or an error) | debian (2 only).
# Every tarball is checked against its sha256 below. One line on stderr says which source is used
# (stderr: `make` sends CMake's own output to /dev/null). Sources are cached inside the clone
# (.deps/, git-ignored). Idempotent: a stamp file in INSTALL_PREFIX skips work already done.
set -euo pipefail

backend=${1:?backend (openmp|cuda)}
prefix=${2:?install prefix}
repo=$(cd "$(dirname "$0")/.." && pwd)
deps="$repo/.deps"
stamp="$prefix/.polydem-kokkos-$backend"
jobs=${POLYDEM_JOBS:-$(nproc)}

release=4.6.01
release_url=https://github.com/kokkos/kokkos/releases/download/$release/kokkos-$release.tar.gz
release_sha256=b9d70e4653b87a06dbb48d63291bf248058c7c7db4bd91979676ad5609bb1a3a
# Debian 12's Sources index (apt-cache showsrc trilinos=13.2.0-4).
trilinos_sha256=0ddb47784ba7b8a6b9a07a4822b33be508feb4ccd54301b2a5d10c9e54524b90

say() { echo "[kokkos] $*" >&2; }
sha_ok() { [ "$(sha256sum "$1" | cut -d' ' -f1)" = "$2" ]; }

if [ -f "$stamp" ]; then
  say "$(cat "$stamp") (already built in $prefix)"
  exit 0
fi
mkdir -p "$deps/download"

choice=${POLYDEM_KOKKOS_SOURCE:-auto}
case "$choice" in auto|release|debian) ;; *) say "POLYDEM_KOKKOS_SOURCE=$choice: auto, release or debian"; exit 1 ;; esac

# Prints the path of a checked Kokkos $release tarball, or nothing (with the reason on stderr).
release_tarball() {
  [ "$choice" != debian ] || return 0
  if [ "$backend" = cuda ]; then
    say "Kokkos $release not used for CUDA: it does not compile with CUDA 13 (README)"; return 0
  fi
  if [ -n "${POLYDEM_KOKKOS_TARBALL:-}" ]; then
    sha_ok "$POLYDEM_KOKKOS_TARBALL" "$release_sha256" \
      || { say "error: POLYDEM_KOKKOS_TARBALL=$POLYDEM_KOKKOS_TARBALL is not the Kokkos $release release (sha256)"; exit 1; }
    echo "$POLYDEM_KOKKOS_TARBALL"; return 0
  fi
  local cached=$deps/download/kokkos-$release.tar.gz
  if [ -f "$cached" ] && sha_ok "$cached" "$release_sha256"; then echo "$cached"; return 0; fi
  rm -f "$cached"
  command -v curl >/dev/null || { say "no curl: download of Kokkos $release skipped"; return 0; }
  if ! curl -fsSL --connect-timeout 5 --max-time 60 -o "$cached.part" "$release_url" 2>/dev/null; then
    rm -f "$cached.part"; say "download of $release_url failed (no network?)"; return 0
  fi
  if ! sha_ok "$cached.part" "$release_sha256"; then
    rm -f "$cached.part"; say "download of $release_url has the wrong sha256: discarded"; return 0
  fi
  mv "$cached.part" "$cached"; echo "$cached"
}

tarball=$(release_tarball) || exit 1
if [ -z "$tarball" ] && [ "$choice" = release ]; then say "error: no Kokkos $release (POLYDEM_KOKKOS_SOURCE=release)"; exit 1; fi
if [ -n "$tarball" ]; then
  version=$release
  src="$deps/kokkos-$release"
  source_line="source: Kokkos $release release tarball $tarball (sha256 ok), deprecated code off"
  if [ ! -f "$src/.extracted" ]; then
    rm -rf "$src" && mkdir -p "$deps"
    tar xzf "$tarball" -C "$deps"
    [ -f "$src/CMakeLists.txt" ] || { say "error: $tarball has no kokkos-$release/ folder"; exit 1; }
    touch "$src/.extracted"
  fi
else
  version=3.4.01
  src="$deps/kokkos-3.4.01"
  source_line="source: Kokkos 3.4.01 from Debian's trilinos 13.2.0 source package (patched: cmake/kokkos-patches)"
  if [ ! -f "$src/.extracted" ]; then
    tarball="$deps/download/trilinos_13.2.0.orig.tar.gz"
    if [ ! -f "$tarball" ]; then
      say "fetching Debian source package trilinos 13.2.0 (apt-get source --download-only)"
      (cd "$deps/download" && apt-get source --download-only -qq trilinos=13.2.0-4 >/dev/null 2>&1 \
         || apt-get source --download-only -qq trilinos >/dev/null)
    fi
    [ -f "$tarball" ] || { say "error: $tarball missing; run scripts/install_packages.sh (adds deb-src)"; exit 1; }
    sha_ok "$tarball" "$trilinos_sha256" || { say "error: $tarball has the wrong sha256"; exit 1; }
    say "$(basename "$tarball"): sha256 ok"
    rm -rf "$src" "$deps/extract"; mkdir -p "$deps/extract"
    tar xzf "$tarball" -C "$deps/extract" --wildcards '*/packages/kokkos/*'
    mv "$deps"/extract/*/packages/kokkos "$src"
    rm -rf "$deps/extract" "$deps"/download/trilinos_*
    grep -q "3.4.01" "$src/master_history.txt" || { say "error: not Kokkos 3.4.01"; exit 1; }
    for p in "$repo"/cmake/kokkos-patches/*.patch; do
      [ -e "$p" ] || continue
      say "applying $(basename "$p")"
      patch -d "$src" -p1 -s < "$p"
    done
    touch "$src/.extracted"
  fi
fi
say "$source_line"

build="$prefix-build"; mkdir -p "$build"
common=(-G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_INSTALL_PREFIX="$prefix"
        -DCMAKE_CXX_STANDARD=17 -DKokkos_ENABLE_SERIAL=ON -DKokkos_ENABLE_TESTS=OFF)
[ "$version" = 3.4.01 ] || common+=(-DKokkos_ENABLE_DEPRECATED_CODE_4=OFF)
case "$backend" in
  openmp)
    extra=(-DKokkos_ENABLE_OPENMP=ON) ;;
  cuda)
    # H100: Kokkos_ARCH_HOPPER90 is added by patch 0004 (-arch=sm_90); 0001-0003 port to CUDA 13.
    extra=(-DKokkos_ENABLE_CUDA=ON -DKokkos_ENABLE_CUDA_LAMBDA=ON -DKokkos_ARCH_HOPPER90=ON
           -DCMAKE_CXX_COMPILER="$src/bin/nvcc_wrapper" -DKokkos_ENABLE_OPENMP=OFF) ;;
  *) say "unknown backend '$backend' (openmp|cuda)"; exit 1 ;;
esac
say "building Kokkos $version ($backend) into $prefix"
cmake -S "$src" -B "$build" "${common[@]}" "${extra[@]}" > "$build.configure.log" 2>&1 \
  || { tail -30 "$build.configure.log"; exit 1; }
cmake --build "$build" -j "$jobs" > "$build.build.log" 2>&1 || { tail -40 "$build.build.log"; exit 1; }
cmake --install "$build" > /dev/null
echo "$source_line; backend $backend" > "$stamp"
