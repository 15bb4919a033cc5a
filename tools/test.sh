#!/usr/bin/env bash
# The whole test suite on a fresh Debian 12 machine: set-up, build (release preset), ctest.
# README command 2; .ci/run calls it. Extra arguments go to ctest (e.g. -L envs, -LE slow).
set -euo pipefail
cd "$(dirname "$0")/.."
tools/setup.sh
extra=()
if [ "${CI:-}" = true ]; then extra+=(-DFORMATION_WARNINGS_AS_ERRORS=ON); fi
cmake --preset release "${extra[@]}" >/dev/null
cmake --build --preset release -j "$(nproc)"
ctest --preset release "$@"
