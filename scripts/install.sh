#!/usr/bin/env bash
# Installs every system and Python dependency of NeuroCERIL and builds the package.
# Debian/Ubuntu; run as root or with sudo available.
set -euo pipefail
cd "$(dirname "$0")/.."

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi

export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
# valgrind: benchmarks/instructions.py counts instructions under callgrind (and a test).
$SUDO apt-get install -y -qq --no-install-recommends \
  build-essential libeigen3-dev libgtest-dev valgrind >/dev/null

PY=${PYTHON:-python3}
"$PY" -m pip install -q --upgrade pip
"$PY" -m pip install -q cmake ninja "scikit-build-core>=0.10" "pybind11>=2.12"
# test: pytest, ruff, hypothesis; docs: MkDocs with mkdocs-material and mkdocstrings
# (scripts/test.sh builds the site with --strict)
"$PY" -m pip install -q ".[test,docs]"
echo "neuroceril installed for $("$PY" -c 'import sys; print(sys.executable)')"

# ---------------------------------------------------------------------------- ROS 1 bridge
# Debian's ROS 1 packages are built for /usr/bin/python3.  The bridge needs one interpreter
# that sees them and the neuroceril package with its C++ module: a venv on /usr/bin/python3
# with --system-site-packages (build/ros/venv).  The catkin workspace build/ros/ws
# (src/neuroceril -> ros/) is built with it, so messages are generated the catkin way and
# rosrun starts the nodes with it.  actionlib (the execute action) and diagnostic_msgs
# (/diagnostics) are Debian packages too.  NEUROCERIL_ROS=0 skips this section
# (ros/README.md).
if [ "${NEUROCERIL_ROS:-1}" != "0" ]; then
  $SUDO apt-get install -y -qq --no-install-recommends \
    ros-core rosbash catkin ros-message-generation ros-message-runtime ros-std-msgs \
    libstd-msgs-dev python3-std-msgs python3-rospy python3-roslaunch \
    python3-actionlib python3-actionlib-msgs ros-actionlib-msgs libactionlib-msgs-dev \
    python3-diagnostic-msgs ros-diagnostic-msgs \
    python3-dev python3-venv cmake make g++ >/dev/null
  ROS_VENV=build/ros/venv
  if ! "$ROS_VENV/bin/python" -c "import rospy" >/dev/null 2>&1; then
    rm -rf "$ROS_VENV"
    /usr/bin/python3 -m venv --system-site-packages "$ROS_VENV"
  fi
  "$ROS_VENV/bin/python" -m pip install -q --upgrade pip
  "$ROS_VENV/bin/python" -m pip install -q cmake ninja "scikit-build-core>=0.10" "pybind11>=2.12"
  "$ROS_VENV/bin/python" -m pip install -q --no-build-isolation -C build-dir=build/ros/wheel \
    ".[test]"
  mkdir -p build/ros/ws/src
  ln -sfn ../../../../ros build/ros/ws/src/neuroceril
  # Debian's cmake (not a pip one on PATH) runs catkin
  if ! (cd build/ros/ws && PATH=/usr/bin:/bin catkin_make \
          -DPYTHON_EXECUTABLE="$(pwd)/../venv/bin/python" -DCATKIN_ENABLE_TESTING=OFF \
          >../catkin_make.log 2>&1); then
    cat build/ros/catkin_make.log
    exit 1
  fi
  echo "ROS bridge ready: source build/ros/ws/devel/setup.bash && rosrun neuroceril bridge.py"
fi
