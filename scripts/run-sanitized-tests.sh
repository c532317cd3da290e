#!/usr/bin/env bash
# The test suite under AddressSanitizer and UBSan (build-sanitize, scripts/sanitize-build.sh):
# every test but the nineteen longest there (SLOW below: a 300-frame render, a 300-posture
# rating sweep, the signal test and sixteen tracking runs, 2-6 minutes each under the
# sanitizers); the host code they run is run by the shorter tracking and CLI tests too.
#   scripts/run-sanitized-tests.sh [ctest options]
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/sanitize-build.sh handtrack handtrack_tests
SLOW='^(Synthetic\.TransitionsSequenceOnDisk|Tracking\.(ShortTransitionsSequenceStaysAccurate|LosesAndFindsTheHandAgain|PredictionFollowsSteadyMotion|FactoredResamplingTracks|HandJumpsCatchASuddenFist|FitsTheSizeOfASmallerAndALargerHand|HandAwayWithAFaceInViewIsNotCalledValid|AHandOfAnotherSizeIsWithheldByTheStereoDepthCheck|AModelOfAnotherSizeIsNotCalledValid|AModelOfAnotherSizeIsFittedOfItself|ABareForearmStartsNoFitThatGrowsTheModel|AMovingThumbIsTrackedAndDrivesTheGifuThumb|TheHandsProportionsAreFittedOfThemselves|ALostHandIsFoundAgainWhereItWas|TheShapeIsFittedAgainAfterALongLossNotAfterAShortOne|TheDepthCueBringsTheRealFrameCloser)|Rating\.SweepTruthRarelyTiesWithAPerturbation|TrackCommand\.SigintAndSigtermStopAtAFrameKeepingEveryOutput)$'
# use_sigaltstack=0: LLVM (inside PoCL) gives the thread that sets up the OpenCL device a
# signal stack of its own, and ASan's clean-up at that thread's end then fails to unmap it
# ("unable to unmap"; the warm start of --backend auto sets the device up on such a thread).
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:use_sigaltstack=0 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
ctest --test-dir build-sanitize --output-on-failure -j 2 -E "$SLOW" "$@"
