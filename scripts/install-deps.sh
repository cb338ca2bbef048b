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
  # ROS 2 recordings (docs/bags.md): MCAP chunks (zstd, lz4), CRC32, rosbag2's SQLite3 storage
  libzstd-dev liblz4-dev zlib1g-dev libsqlite3-dev
)
# tests: rosbag2 recordings are written, and result.mcap checked, with the MCAP project's and
# Foxglove's TypeScript libraries (tests/node/package.json, exact versions in its lock file),
# installed from the npm registry at set-up with Node.js (Debian's nodejs and npm when no node is
# on the machine; a machine with NodeSource's nodejs already has npm).

if ! command -v npm >/dev/null 2>&1; then
  PACKAGES+=(nodejs npm)
fi

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ "$(id -u)" -ne 0 ]; then
  SUDO=sudo
else
  SUDO=
fi
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
else
  echo "install-deps: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# The tests' npm packages, once (npm ci installs exactly the lock file's versions).
NODE_DIR="$(cd "$(dirname "$0")/.." && pwd)/tests/node"
if [ ! -f "$NODE_DIR/node_modules/.package-lock.json" ] || [ "$NODE_DIR/package-lock.json" -nt "$NODE_DIR/node_modules/.package-lock.json" ]; then
  echo "install-deps: npm ci in tests/node"
  (cd "$NODE_DIR" && npm ci --no-audit --no-fund --loglevel=error)
fi
