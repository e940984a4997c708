#!/usr/bin/env bash
# Installs every system and Python dependency of NeuroCERIL and builds the package.
# Debian/Ubuntu; run as root or with sudo available.
set -euo pipefail
cd "$(dirname "$0")/.."

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi

export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends \
  build-essential libeigen3-dev libgtest-dev >/dev/null

PY=${PYTHON:-python3}
"$PY" -m pip install -q --upgrade pip
"$PY" -m pip install -q cmake ninja "scikit-build-core>=0.10" "pybind11>=2.12"
"$PY" -m pip install -q ".[test]"
echo "neuroceril installed for $("$PY" -c 'import sys; print(sys.executable)')"
