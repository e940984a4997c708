#!/usr/bin/env bash
# Runs every test: the C++ engine's unit tests (ctest) and the Python suite (pytest).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}

cmake -S . -B build/ctest -G Ninja -DNEUROCERIL_PYTHON=OFF -DNEUROCERIL_BUILD_TESTS=ON >/dev/null
cmake --build build/ctest
ctest --test-dir build/ctest --output-on-failure

"$PY" -m pytest -q
