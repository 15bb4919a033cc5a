#!/usr/bin/env bash
# usage: run_install_test.sh <build dir> <consumer source dir> <c++ compiler>
set -euo pipefail
build=$1 consumer=$2 cxx=$3
work=$(mktemp -d /tmp/formation-install.XXXXXX)
trap 'rm -rf "$work"' EXIT
cmake --install "$build" --prefix "$work/prefix" >"$work/install.log"
cmake -S "$consumer" -B "$work/build" -DCMAKE_PREFIX_PATH="$work/prefix" \
      -DCMAKE_CXX_COMPILER="$cxx" -DCMAKE_BUILD_TYPE=Release >"$work/configure.log" \
  || { cat "$work/configure.log"; exit 1; }
cmake --build "$work/build" -j2 >"$work/build.log" || { cat "$work/build.log"; exit 1; }
"$work/build/consumer"
