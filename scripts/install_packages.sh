#!/usr/bin/env bash
# Installs the Debian packages polydem needs, skipping those already present. Idempotent.
# Also adds a deb-src entry so that `apt-get source trilinos` (the Kokkos 3.4.01 source) works.
set -euo pipefail

packages=(cmake ninja-build g++ make pkg-config dpkg-dev xz-utils patch curl
          libopenmpi-dev openmpi-bin libhdf5-openmpi-dev
          libeigen3-dev libtomlplusplus-dev libcli11-dev libgtest-dev libgmock-dev
          python3 python3-numpy python3-scipy python3-matplotlib python3-h5py lammps)

sudo_cmd=()
if [ "$(id -u)" != 0 ]; then sudo_cmd=(sudo); fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

# deb-src entry for the trilinos source package (Kokkos lives in packages/kokkos of it).
src_list=/etc/apt/sources.list.d/polydem-deb-src.sources
need_update=0
if ! grep -rqs "^Types:.*deb-src" /etc/apt/sources.list.d/ && ! grep -qs "^deb-src" /etc/apt/sources.list 2>/dev/null; then
  printf 'Types: deb-src\nURIs: http://deb.debian.org/debian\nSuites: bookworm\nComponents: main\nSigned-By: /usr/share/keyrings/debian-archive-keyring.gpg\n' \
    | "${sudo_cmd[@]}" tee "$src_list" >/dev/null
  need_update=1
fi

if [ ${#missing[@]} -gt 0 ] || [ $need_update = 1 ]; then
  export DEBIAN_FRONTEND=noninteractive
  "${sudo_cmd[@]}" apt-get update -qq
fi
if [ ${#missing[@]} -gt 0 ]; then
  echo "[install_packages] installing: ${missing[*]}"
  "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
else
  echo "[install_packages] all Debian packages present"
fi
