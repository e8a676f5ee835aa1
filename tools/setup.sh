#!/usr/bin/env bash
# Install the system packages silo needs on Debian/Ubuntu (as root through
# apt-get), or say exactly what to install. With --mpi, also what the `mpi`
# feature needs: Open MPI and libclang for rsmpi's bindings; with --lint,
# the script linter tools/check-scripts.sh runs (Debian's shellcheck).
set -euo pipefail
need=()
for flag in "$@"; do
  case $flag in
    --mpi)
      command -v mpirun >/dev/null || need+=(openmpi-bin)
      pkg-config --exists ompi 2>/dev/null || need+=(libopenmpi-dev)
      ls /usr/lib/llvm-*/lib/libclang.so* /usr/lib/x86_64-linux-gnu/libclang*.so* >/dev/null 2>&1 || need+=(libclang-dev)
      ;;
    --lint) command -v shellcheck >/dev/null || need+=(shellcheck) ;;
    *) echo "setup.sh: unknown option $flag (--mpi, --lint)" >&2; exit 2 ;;
  esac
done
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
  apt-get install -y -qq --no-install-recommends build-essential pkg-config libhdf5-dev hdf5-tools xz-utils "${need[@]}" >/dev/null
elif command -v sudo >/dev/null && sudo -n true 2>/dev/null; then
  sudo apt-get update -qq
  sudo DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends build-essential pkg-config libhdf5-dev hdf5-tools xz-utils "${need[@]}" >/dev/null
else
  echo "silo needs these system packages: ${need[*]}" >&2
  echo "install them with: sudo apt-get install -y ${need[*]}" >&2
  exit 1
fi
command -v cargo >/dev/null || { echo "silo needs Rust (cargo): https://rustup.rs" >&2; exit 1; }
