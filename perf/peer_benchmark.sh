#!/usr/bin/env bash
# The peer benchmark (perf/peer_mediapipe.py): MediaPipe Hands on both views against
# `handtrack track` on the same frames, in one invocation; each ratio with the share of
# frames where MediaPipe finds the hand (it counts at 90 % and more) and the CPU named. A
# DIR is a sequence folder (left/, right/ PNGs) or a recording (left.mp4, right.mp4). Makes
# its own virtual environment (build/peer-venv, mediapipe==0.10.14 from PyPI, whose models
# ship in the wheel) and builds handtrack first if needed.
#   perf/peer_benchmark.sh DIR... [--frames N] [--rounds N] [--json FILE] [-- handtrack options]
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=build/peer-venv
if [ ! -x "$VENV/bin/python" ] || ! "$VENV/bin/python" -c "import mediapipe" 2>/dev/null; then
  python3 -m venv "$VENV"
  "$VENV/bin/pip" install --quiet mediapipe==0.10.14
fi
[ -x build/handtrack ] || scripts/setup.sh
export GLOG_minloglevel=2 TF_CPP_MIN_LOG_LEVEL=2  # MediaPipe's start-up chatter
exec "$VENV/bin/python" perf/peer_mediapipe.py "$@"
