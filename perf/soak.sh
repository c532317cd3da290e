#!/usr/bin/env bash
# The soak: 10,000 frames through `handtrack track` (perf/soak.py says what it checks).
#   perf/soak.sh [--frames N] [--json FILE] [-- handtrack track options]
set -euo pipefail
cd "$(dirname "$0")/.."
[ -x build/handtrack ] || scripts/setup.sh
exec python3 perf/soak.py "$@"
