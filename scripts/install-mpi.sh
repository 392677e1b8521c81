#!/usr/bin/env bash
# What the `mpi` feature of the `sable` command needs to build and run (Debian/Ubuntu): OpenMPI's
# library, headers and launcher, and libclang for rsmpi's bindings. Installs only what is missing.
set -euo pipefail
need=()
for pkg in libopenmpi-dev openmpi-bin libclang-dev clang; do
  dpkg -s "$pkg" >/dev/null 2>&1 || need+=("$pkg")
done
if [ ${#need[@]} -gt 0 ]; then
  sudo=""
  [ "$(id -u)" -ne 0 ] && sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${need[@]}"
fi
mpirun --version | head -1
