#!/usr/bin/env bash
# Builds Kokkos 3.4.01 from Debian's trilinos 13.2.0 source package (packages/kokkos) and installs it.
#   scripts/bootstrap_kokkos.sh BACKEND INSTALL_PREFIX      BACKEND = openmp | cuda
# The source is cached inside the clone (.deps/, git-ignored); nothing is downloaded from anywhere
# but Debian. Patches in cmake/kokkos-patches/ are applied once to the extracted tree.
# Idempotent: a stamp file in INSTALL_PREFIX skips work already done.
set -euo pipefail

backend=${1:?backend (openmp|cuda)}
prefix=${2:?install prefix}
repo=$(cd "$(dirname "$0")/.." && pwd)
deps="$repo/.deps"
src="$deps/kokkos-3.4.01"
stamp="$prefix/.polydem-kokkos-$backend"
jobs=${POLYDEM_JOBS:-$(nproc)}

if [ -f "$stamp" ]; then exit 0; fi

if [ ! -f "$src/.extracted" ]; then
  mkdir -p "$deps/download"
  tarball=$(ls "$deps"/download/trilinos_13.2.0.orig.tar.gz 2>/dev/null || true)
  if [ -z "$tarball" ]; then
    echo "[kokkos] fetching Debian source package trilinos 13.2.0 (apt-get source --download-only)"
    (cd "$deps/download" && apt-get source --download-only -qq trilinos=13.2.0-4 >/dev/null 2>&1 \
       || apt-get source --download-only -qq trilinos >/dev/null)
    tarball="$deps/download/trilinos_13.2.0.orig.tar.gz"
  fi
  [ -f "$tarball" ] || { echo "[kokkos] error: $tarball missing; run scripts/install_packages.sh (adds deb-src)" >&2; exit 1; }
  rm -rf "$src" "$deps/extract"; mkdir -p "$deps/extract"
  tar xzf "$tarball" -C "$deps/extract" --wildcards '*/packages/kokkos/*'
  mv "$deps"/extract/*/packages/kokkos "$src"
  rm -rf "$deps/extract" "$deps/download"
  grep -q "3.4.01" "$src/master_history.txt" || { echo "[kokkos] error: not Kokkos 3.4.01" >&2; exit 1; }
  for p in "$repo"/cmake/kokkos-patches/*.patch; do
    [ -e "$p" ] || continue
    echo "[kokkos] applying $(basename "$p")"
    patch -d "$src" -p1 -s < "$p"
  done
  touch "$src/.extracted"
fi

build="$prefix-build"; mkdir -p "$build"
common=(-G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_INSTALL_PREFIX="$prefix"
        -DCMAKE_CXX_STANDARD=17 -DKokkos_ENABLE_SERIAL=ON -DKokkos_ENABLE_TESTS=OFF)
case "$backend" in
  openmp)
    extra=(-DKokkos_ENABLE_OPENMP=ON) ;;
  cuda)
    # H100: Kokkos_ARCH_HOPPER90 is added by patch 0004 (-arch=sm_90); 0001-0003 port to CUDA 13.
    extra=(-DKokkos_ENABLE_CUDA=ON -DKokkos_ENABLE_CUDA_LAMBDA=ON -DKokkos_ARCH_HOPPER90=ON
           -DCMAKE_CXX_COMPILER="$src/bin/nvcc_wrapper" -DKokkos_ENABLE_OPENMP=OFF) ;;
  *) echo "[kokkos] unknown backend '$backend' (openmp|cuda)" >&2; exit 1 ;;
esac
echo "[kokkos] building Kokkos 3.4.01 ($backend) into $prefix"
cmake -S "$src" -B "$build" "${common[@]}" "${extra[@]}" > "$build.configure.log" 2>&1 \
  || { tail -30 "$build.configure.log"; exit 1; }
cmake --build "$build" -j "$jobs" > "$build.build.log" 2>&1 || { tail -40 "$build.build.log"; exit 1; }
cmake --install "$build" > /dev/null
touch "$stamp"
