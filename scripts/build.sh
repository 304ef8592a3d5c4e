#!/usr/bin/env bash
# Configures and builds the project into ./build (Release, Ninja). Extra arguments go to CMake,
# e.g. scripts/build.sh -DASAN_ENABLED=ON. BUILD_DIR overrides the folder.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build}
JOBS=${JOBS:-$(nproc)}
cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release "$@"
cmake --build "$BUILD_DIR" -j "$JOBS"
