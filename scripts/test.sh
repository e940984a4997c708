#!/usr/bin/env bash
# Runs every test: the C++ engine's unit tests (ctest), the Python style checks (ruff), the
# documentation's build (mkdocs --strict) and the Python suite (pytest).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}

cmake -S . -B build/ctest -G Ninja -DNEUROCERIL_PYTHON=OFF -DNEUROCERIL_BUILD_TESTS=ON >/dev/null
cmake --build build/ctest
ctest --test-dir build/ctest --output-on-failure

# Style: PEP 8 and the lint rules of pyproject.toml, and ruff's formatting.
"$PY" -m ruff check .
"$PY" -m ruff format --check .

# The documentation site: a broken link or anchor, a missing snippet or a docstring
# griffe cannot read fails (mkdocs.yml); the site goes to site/ (ignored by git).
NO_MKDOCS_2_WARNING=1 "$PY" -m mkdocs build --strict --quiet

"$PY" -m pytest -q

# ROS 1 bridge: the integration tests run under the interpreter that has rospy and
# neuroceril (set up by scripts/install.sh); the pytest run above skips them.
if [ -x build/ros/venv/bin/python ] && [ -f build/ros/ws/devel/setup.bash ] \
    && command -v roscore >/dev/null; then
  (
    set +u
    # shellcheck disable=SC1091
    source build/ros/ws/devel/setup.bash
    set -u
    OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} build/ros/venv/bin/python -m pytest -q \
      tests/test_ros_bridge.py tests/test_ros_recovery.py
  )
elif [ "${CI:-}" = "true" ]; then
  echo "ROS bridge integration tests cannot run: ROS 1 or build/ros missing" >&2
  exit 1
else
  echo "ROS bridge integration tests not run: ROS 1 or build/ros missing (scripts/install.sh)"
fi
