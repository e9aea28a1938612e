#!/usr/bin/env bash
# Installs every Debian package Lightbone needs to build, test and run its demo.
# Idempotent: when everything is already there it prints nothing and exits 0.
# Usage: deploy/install-deps.sh        (as root, or with sudo available)
set -euo pipefail

PACKAGES=(
  # toolchain
  build-essential cmake pkg-config ccache git
  # wire: gRPC, protobuf, abseil, the standard health/reflection protos
  libgrpc++-dev libprotobuf-dev protobuf-compiler protobuf-compiler-grpc grpc-proto libabsl-dev
  # geometry, rendering, images, storage, formats
  libosmesa6-dev libopencv-core-dev libopencv-imgproc-dev libopencv-imgcodecs-dev
  libeigen3-dev librocksdb-dev libassimp-dev
  # CGAL (header-only: Delaunay, AABB trees, Poisson, mesh processing; pulls Boost 1.74, GMP, MPFR)
  libcgal-dev
  # CLI and JSON
  nlohmann-json3-dev libcli11-dev
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev
  # integration tests: JSON assertions, YAML and shell checks of deploy/
  jq python3-yaml shellcheck
  # sample data (sweethome3d-furniture / libcgal-demo are downloaded, not installed)
  unzip ca-certificates
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
[ ${#missing[@]} -eq 0 ] && exit 0

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "install-deps: installing ${#missing[@]} packages: ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "install-deps: done"
