"""Track the hand in a recorded stereo clip (left.mp4, right.mp4, calib.yml) and print the
keypoints of every frame with a valid estimate, one JSON object a line.

    python3 examples/track_clip.py tests/data/real_webcam_pair
"""
import argparse
import json
import os

import cv2

import handtrack

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("clip", help="folder with left.mp4, right.mp4 and calib.yml")
parser.add_argument("--backend", default="auto", help="cpu | reference | opencl | auto")
parser.add_argument("--max-frames", type=int, default=-1)
args = parser.parse_args()

tracker = handtrack.Tracker(calib=os.path.join(args.clip, "calib.yml"), backend=args.backend)
videos = [cv2.VideoCapture(os.path.join(args.clip, name)) for name in ("left.mp4", "right.mp4")]
while tracker.frames != args.max_frames:
    frames = [v.read() for v in videos]
    if not all(ok for ok, _ in frames):
        break
    result = tracker.track(frames[0][1], frames[1][1])
    if result.valid:
        print(json.dumps({"frame": result.frame, "keypoints_mm": result.keypoints.tolist()}), flush=True)
