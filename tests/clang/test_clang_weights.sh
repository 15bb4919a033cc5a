#!/usr/bin/env bash
# A second compiler: builds `formation` with Clang in its own build directory and checks that a
# short training run of the default config trains to the weights of the GCC build's run, by
# `formation inspect --json` (weights_sha256; the file hashes differ by the recorded build
# fingerprint). The Clang build runs once on the automatic kernel path and once on the baseline
# path, the GCC build on the automatic one.
#
# Environment: FORMATION_BIN (the GCC build's formation), SOURCE_DIR (the project),
# CLANG_BUILD_DIR (where to build), optionally CLANGXX (default clang++) and ITERATIONS (300).
# Exit 77 (ctest: skipped) with the reason printed when Clang is not installed.
set -euo pipefail

clangxx=${CLANGXX:-clang++}
if ! command -v "$clangxx" >/dev/null 2>&1; then
  echo "skipped: $clangxx is not installed (tools/setup.sh installs Debian's clang)"
  exit 77
fi
: "${FORMATION_BIN:?FORMATION_BIN must name the formation binary of the GCC build}"
: "${SOURCE_DIR:?SOURCE_DIR must name the project}"
: "${CLANG_BUILD_DIR:?CLANG_BUILD_DIR must name the Clang build directory}"
iterations=${ITERATIONS:-300}

launcher=()
if command -v ccache >/dev/null 2>&1; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
echo "configuring $CLANG_BUILD_DIR with $("$clangxx" --version | head -n 1)"
cmake -S "$SOURCE_DIR" -B "$CLANG_BUILD_DIR" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_CXX_COMPILER="$clangxx" "${launcher[@]}" -DFORMATION_BUILD_TESTS=OFF \
  -DFORMATION_BUILD_BENCH=OFF -DFORMATION_BUILD_ROS_NODE=OFF -DFORMATION_BUILD_MPI=OFF \
  >"$CLANG_BUILD_DIR.configure.log" 2>&1 || { cat "$CLANG_BUILD_DIR.configure.log"; exit 1; }
cmake --build "$CLANG_BUILD_DIR" -j2 --target formation >"$CLANG_BUILD_DIR.build.log" 2>&1 ||
  { tail -n 60 "$CLANG_BUILD_DIR.build.log"; exit 1; }
clang_bin="$CLANG_BUILD_DIR/trainer/formation"

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
export OMP_WAIT_POLICY=passive
train() {  # binary, run name, extra flags...
  local bin=$1 name=$2
  shift 2
  "$bin" train --out "$work/$name" --iterations "$iterations" --eval-episodes 0 --plot false \
    "$@" >"$work/$name.log" 2>&1 || { cat "$work/$name.log"; exit 1; }
}
weights() {  # binary, actor.bin
  "$1" inspect "$2" --json | python3 -c 'import json, sys; print(json.load(sys.stdin)["weights_sha256"])'
}

train "$FORMATION_BIN" gcc
train "$clang_bin" clang
train "$clang_bin" clang-baseline --kernel-isa baseline
want=$(weights "$FORMATION_BIN" "$work/gcc/actor.bin")
status=0
for name in clang clang-baseline; do
  got=$(weights "$FORMATION_BIN" "$work/$name/actor.bin")
  if [ "$got" = "$want" ]; then
    echo "$name: weights sha256 $got, the GCC build's"
  else
    echo "$name: weights sha256 $got differ from the GCC build's $want"
    status=1
  fi
done
exit $status
