#!/usr/bin/env bash
# usage: run_install_test.sh <build dir> <consumer source dir> <c++ compiler>
# Installs into a temporary prefix, builds and runs a find_package(formation) consumer, and imports
# the installed Python package when the build has one.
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
# The Python package, when the build has it (FORMATION_BUILD_PYTHON): importable from the prefix
# with PYTHONPATH as docs/python.md says, and it runs a step.
for site in "$work"/prefix/lib*/python3/dist-packages; do
  [ -d "$site/formation" ] || continue
  PYTHONPATH="$site" /usr/bin/python3 -c "
import formation, numpy as np
env = formation.FormationEnv(num_formations=4, seed=1)
obs = env.reset()
obs, rewards, ends = env.step(np.zeros((4, obs.shape[1], 2), np.float32))
assert obs.shape == (4, 4, 12) and rewards.shape == (4, 4) and ends.shape == (4,), obs.shape
print('installed python package: ok,', formation.__file__)
"
done
