#!/usr/bin/env python3
"""Scores a tracking output on a real clip against MediaPipe-stereo's keypoints (the peer
benchmark's triangulated landmarks, e.g. tests/data/real_webcam_pair/mediapipe_stereo.jsonl),
which stand in for a ground truth the clip does not have. Prints, in the issue's terms: the
share of the frames where MediaPipe finds the hand that the tracker calls valid; the median
and mean over those frames of the mean keypoint distance to MediaPipe's (21 keypoints, mm);
the share of valid frames more than 40 mm from it; and the frames called valid where
MediaPipe does not find the hand in both views.

    perf/real_clip.py REFERENCE.jsonl ESTIMATE.jsonl [--frames]
"""
import json
import math
import statistics
import sys


def read(path):
    with open(path) as f:
        return {j["frame"]: j for j in map(json.loads, f)}


def agreement(ref, est):
    """The frames where the reference finds the hand, those of them the estimate calls valid
    (sorted), and the mean keypoint distance (mm, 21 keypoints) on each of those."""
    found = [f for f, j in ref.items() if j["valid"]]
    both = sorted(f for f, j in est.items() if j["valid"] and ref.get(f, {}).get("valid"))
    dist = [sum(math.dist(p, q) for p, q in zip(est[f]["keypoints_mm"], ref[f]["keypoints_mm"]))
            / len(est[f]["keypoints_mm"]) for f in both]
    return found, both, dist


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    if len(args) != 2:
        sys.exit(__doc__)
    ref, est = read(args[0]), read(args[1])
    valid = [f for f, j in est.items() if j["valid"]]
    found, both, dist = agreement(ref, est)
    print(f"MediaPipe-stereo finds the hand on {len(found)} of {len(ref)} frames; "
          f"handtrack valid on {len(valid)} of {len(est)}")
    print(f"  valid where MediaPipe finds it: {len(both)} of {len(found)} "
          f"({100 * len(both) / max(1, len(found)):.1f} %)")
    if dist:
        far = sum(d > 40 for d in dist)
        print(f"  keypoint distance to MediaPipe-stereo on those: median {statistics.median(dist):.1f} mm, "
              f"mean {statistics.mean(dist):.1f} mm; over 40 mm: {far} ({100 * far / len(dist):.1f} %)")
    print(f"  valid where MediaPipe does not find the hand in both views: {len(valid) - len(both)} "
          f"(frames {sorted(set(valid) - set(both))})")
    if "--frames" in sys.argv:
        print("  per frame (frame:mm): " + " ".join(f"{f}:{d:.0f}" for f, d in zip(both, dist)))


if __name__ == "__main__":
    main()
