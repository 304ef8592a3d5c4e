#!/usr/bin/env bash
# README command 2: install dependencies, build, run every test (CTest). Exit code = test result.
# Tests that need ../shared (fixtures, real data) skip with a reason when it is absent; with
# IGEV_REQUIRE_SHARED=1 (as .ci/run sets) they fail instead.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install_deps.sh
./scripts/build.sh
BUILD_DIR=${BUILD_DIR:-build}
ctest --test-dir "$BUILD_DIR" --output-on-failure -j "${JOBS:-$(nproc)}" "$@"
