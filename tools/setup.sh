#!/usr/bin/env bash
# Install the system packages silo needs on Debian/Ubuntu (as root through
# apt-get), or say exactly what to install.
set -euo pipefail
need=()
pkg-config --exists hdf5 2>/dev/null || need+=(libhdf5-dev)
command -v pkg-config >/dev/null || need+=(pkg-config)
command -v cc >/dev/null || need+=(build-essential)
command -v h5dump >/dev/null || need+=(hdf5-tools)
command -v xz >/dev/null || need+=(xz-utils)
if [ ${#need[@]} -eq 0 ]; then
  exit 0
fi
if [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null; then
  echo "installing: ${need[*]}" >&2
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends build-essential pkg-config libhdf5-dev hdf5-tools xz-utils >/dev/null
elif command -v sudo >/dev/null && sudo -n true 2>/dev/null; then
  sudo apt-get update -qq
  sudo DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends build-essential pkg-config libhdf5-dev hdf5-tools xz-utils >/dev/null
else
  echo "silo needs these system packages: ${need[*]}" >&2
  echo "install them with: sudo apt-get install -y build-essential pkg-config libhdf5-dev hdf5-tools xz-utils" >&2
  exit 1
fi
command -v cargo >/dev/null || { echo "silo needs Rust (cargo): https://rustup.rs" >&2; exit 1; }
