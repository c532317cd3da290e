#!/usr/bin/env bash
# Builds ./build-sanitize: clang, AddressSanitizer and UBSan, libFuzzer coverage, the tests
# and the fuzz targets. Installs clang and its runtime libraries first if missing.
#   scripts/sanitize-build.sh [CMAKE_TARGET...]   (default: everything)
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh > /dev/null  # the ordinary dependencies (and the Release build)
missing=()
for p in clang libclang-rt-14-dev; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
cmake -S . -B build-sanitize -DCMAKE_CXX_COMPILER=clang++ -DHANDTRACK_FUZZ=ON \
  -DHANDTRACK_SANITIZE=address,undefined -DHANDTRACK_BUILD_BENCHMARKS=OFF \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" \
  > build-sanitize-configure.log 2>&1 || { cat build-sanitize-configure.log; exit 1; }
if [ $# -gt 0 ]; then
  cmake --build build-sanitize -j "$(nproc)" --target "$@"
else
  cmake --build build-sanitize -j "$(nproc)"
fi
