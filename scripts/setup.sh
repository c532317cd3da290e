#!/usr/bin/env bash
# Installs every Debian package handtrack needs (only those missing), then configures and
# builds it in ./build. Safe to run again: it does only what is left to do.
set -euo pipefail
cd "$(dirname "$0")/.."

PACKAGES=(
  build-essential cmake pkg-config
  libopencv-dev libeigen3-dev
  ocl-icd-opencl-dev opencl-headers opencl-clhpp-headers pocl-opencl-icd clinfo
  libgtest-dev libgmock-dev libbenchmark-dev
  libcli11-dev nlohmann-json3-dev
  libopenmpi-dev openmpi-bin
  pybind11-dev python3-dev python3-pip python3-venv
)

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# The Python module is built for the python3 a user types (a pyenv or venv one before
# Debian's), where it is 3.9-3.11 (Debian 12's pybind11 builds for those): it and its tests
# need NumPy (below 2: that pybind11 predates NumPy 2's ABI), pytest, OpenCV's cv2 (the
# examples) and setuptools with wheel (pip install .). Debian's own interpreter gets
# Debian's packages; any other (a venv, pyenv) gets them from PyPI with its own pip.
PY=$(command -v python3)
PYTHON_MODULE=ON
if ! "$PY" -c 'import sys; sys.exit(not ((3, 9) <= sys.version_info[:2] <= (3, 11)))'; then
  echo "setup: warning: $PY is Python $("$PY" -c 'import platform; print(platform.python_version())'); the" \
       "Python module needs 3.9-3.11 (Debian 12's pybind11) and is not built"
  PYTHON_MODULE=OFF
elif ! "$PY" -c 'import numpy, pytest, cv2, setuptools, wheel, sys; sys.exit(numpy.__version__ >= "2")' 2>/dev/null; then
  if "$PY" -c 'import sys; sys.exit(not (sys.prefix == sys.base_prefix == "/usr"))'; then
    echo "setup: installing Debian's Python packages for $PY"
    SUDO=""
    [ "$(id -u)" -eq 0 ] || SUDO="sudo"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends \
      python3-numpy python3-pytest python3-opencv python3-setuptools python3-wheel
  else
    echo "setup: installing NumPy, pytest, OpenCV and wheel for $PY (pip)"
    "$PY" -m pip install -q "numpy>=1.21,<2" pytest "opencv-python-headless<4.11" setuptools wheel
  fi
fi

cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DPython3_EXECUTABLE="$PY" -DHANDTRACK_PYTHON="$PYTHON_MODULE" \
  > build-configure.log 2>&1 ||
  { cat build-configure.log; exit 1; }
cmake --build build -j "$(nproc)"

# `import handtrack` for that python3: the module just built, installed as `pip install .`
# would (a wheel of it, not a link into build/). Debian's interpreter is marked externally
# managed (PEP 668); this is the project's own module, so it goes in all the same.
[ "$PYTHON_MODULE" = ON ] || exit 0
pipFlags=(-q --no-deps --no-build-isolation --force-reinstall)
pipHelp=$("$PY" -m pip install --help)
[[ "$pipHelp" == *--break-system-packages* ]] && pipFlags+=(--break-system-packages)
HANDTRACK_PREBUILT=build "$PY" -m pip install "${pipFlags[@]}" . > build-python.log 2>&1 ||
  { cat build-python.log; echo "setup: the Python module did not install"; exit 1; }
(cd / && "$PY" -c 'import handtrack') || { echo "setup: the Python module does not import"; exit 1; }
