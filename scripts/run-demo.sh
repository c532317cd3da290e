#!/usr/bin/env bash
# Sets up, then runs the main job on the embedded default: a synthetic stereo sequence is
# rendered, tracked with 3000 particles and scored; the figures are printed.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
exec build/handtrack demo "$@"
