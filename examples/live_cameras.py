"""Track a hand live from two cameras and print its index fingertip (or why there is no
pose); --udp HOST:PORT also sends each valid frame's 21 keypoints as JSON. Ctrl-C stops.

    python3 examples/live_cameras.py --calib calib.yml --cameras 0 1
"""
import argparse
import json
import socket
import sys

import cv2

import handtrack

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--calib", required=True, help="the pair's calibration (handtrack calibrate)")
parser.add_argument("--cameras", type=int, nargs=2, default=[0, 1], metavar=("LEFT", "RIGHT"))
parser.add_argument("--udp", help="HOST:PORT to send the keypoints to")
args = parser.parse_args()

cameras = [cv2.VideoCapture(index) for index in args.cameras]
for index, camera in zip(args.cameras, cameras):
    if not camera.isOpened():
        sys.exit(f"live_cameras: cannot open camera {index}")
tracker = handtrack.Tracker(calib=args.calib)
udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM) if args.udp else None
host, _, port = (args.udp or "").rpartition(":")
try:
    while True:
        # Both grabbed first, then decoded: the two views as close in time as they can be.
        if not all(camera.grab() for camera in cameras):
            sys.exit("live_cameras: a camera stopped")
        left, right = (camera.retrieve()[1] for camera in cameras)
        result = tracker.track(left, right)
        print(result.frame, result.keypoints[8].round(1).tolist() if result.valid else result.reason, flush=True)
        if udp and result.valid:
            udp.sendto(json.dumps({"frame": result.frame, "keypoints_mm": result.keypoints.tolist()}).encode(),
                       (host, int(port)))
except KeyboardInterrupt:
    pass
