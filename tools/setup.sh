#!/usr/bin/env bash
# Installs every Debian package formation needs. Idempotent: when all are present it only checks
# (dpkg-query, well under a second) and touches neither apt's lists nor the network.
#   tools/setup.sh            everything (build, tests, ROS 1 deploy, MPI, Slurm, plots, Clang,
#                             the Python module)
#   FORMATION_SETUP_MINIMAL=1 tools/setup.sh   only what the library and trainer need to build
set -euo pipefail

core=(g++ cmake make pkgconf ccache
      libeigen3-dev libtbb-dev libcereal-dev libcli11-dev librandom123-dev libxxhash-dev libssl-dev
      nlohmann-json3-dev libtomlplusplus-dev
      libgtest-dev libgmock-dev libbenchmark-dev
      python3-matplotlib python3-numpy)
ros=(libroscpp-dev libstd-msgs-dev libgeometry-msgs-dev libnav-msgs-dev libvisualization-msgs-dev
     python3-rosmaster python3-roslaunch python3-rostopic python3-rosnode python3-rosbag rosout
     python3-geometry-msgs python3-nav-msgs python3-visualization-msgs
     python3-rospy python3-std-msgs)  # rospy: the hostile-traffic test's fuzzing publisher
mpi=(openmpi-bin libopenmpi-dev)
slurm=(slurm-wlm munge)  # the Slurm test of formation sweep (tools/slurm-sweep.sbatch)
# the second compiler: tests/clang builds with it and compares the trained weights; libFuzzer
# and the sanitizer runtimes of the fuzz preset (tools/fuzz.sh)
clang=(clang libclang-rt-14-dev)
python=(pybind11-dev python3-pybind11 python3-pytest)  # the Python module (python/, docs/python.md)

wanted=("${core[@]}")
if [ "${FORMATION_SETUP_MINIMAL:-0}" != 1 ]; then
  wanted+=("${ros[@]}" "${mpi[@]}" "${slurm[@]}" "${clang[@]}" "${python[@]}")
fi

missing=()
for p in "${wanted[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$p")
  fi
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#wanted[@]} packages present"
  exit 0
fi

echo "setup: installing ${#missing[@]} packages: ${missing[*]}"
sudo_cmd=()
if [ "$(id -u)" != 0 ]; then sudo_cmd=(sudo); fi
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get -o DPkg::Lock::Timeout=900 update -qq
"${sudo_cmd[@]}" apt-get -o DPkg::Lock::Timeout=900 install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "setup: done"
