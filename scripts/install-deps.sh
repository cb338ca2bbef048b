#!/usr/bin/env bash
# Installs exactly the Debian 12 packages lidvel builds, tests and runs with. Idempotent: it asks
# apt only for what dpkg does not already report as installed, so a second run does nothing.
set -euo pipefail

PACKAGES=(
  g++ cmake make pkg-config          # toolchain
  libeigen3-dev                      # linear algebra, SE(3)
  libceres-dev                       # reference (autodiff) formulation of the lidar cost
  libopencv-dev                      # KLT, RANSAC, DNN, PNG I/O, drawing
  libpcl-dev                         # PCD I/O, Euclidean clustering
  libyaml-cpp-dev                    # scenario, dataset and config files
  libcli11-dev                       # command line
  libspdlog-dev libfmt-dev           # logging and formatting
  nlohmann-json3-dev                 # run.json, metrics.json
  libgtest-dev libgmock-dev          # unit and end-to-end tests
  libbenchmark-dev                   # bench/
  libtbb-dev                         # parallel loops
  libnanoflann-dev                   # k-d trees (crispness, nearest neighbours)
  libboost-dev                       # Boost.Geometry (rotated-box IoU)
  python3-onnx                       # tests: builds the tiny YOLO-shaped ONNX graphs (SPEC §5)
  clang libclang-rt-14-dev           # make fuzz: libFuzzer targets (fuzz/)
  # ROS 1 bags (docs/bags.md): rosbag storage, serialization and the message headers; no ROS
  # master, catkin or Python at run time.
  librosbag-storage-dev libbz2-dev libroscpp-core-dev libstd-msgs-dev libsensor-msgs-dev libnav-msgs-dev
  libgeometry-msgs-dev libtf2-msgs-dev libvisualization-msgs-dev
  # tests: write bags with tools lidvel did not write (python3-rosbag, genpy-generated Livox
  # classes), read result.bag back, decode/encode images for them
  python3-rosbag python3-genpy python3-genmsg python3-std-msgs python3-sensor-msgs python3-nav-msgs
  python3-geometry-msgs python3-tf2-msgs python3-visualization-msgs python3-opencv
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
  exit 0
fi

if [ "$(id -u)" -ne 0 ]; then
  SUDO=sudo
else
  SUDO=
fi
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
