"""handtrack: markerless 3D hand tracking from a calibrated stereo camera.

    import cv2, handtrack
    tracker = handtrack.Tracker(calib="calib.yml")
    result = tracker.track(left_bgr, right_bgr)   # two uint8 arrays as cv2 reads them
    if result.valid:
        print(result.keypoints)                   # 21 x 3, mm, left camera frame

The tracker is the one `handtrack track` runs (the same estimates for the same frames and
seed); errors are HandtrackError with the command's plain messages.
"""
from ._handtrack import Calibration, HandtrackError, Result, RobotHand, Tracker, __version__, synth

__all__ = ["Calibration", "HandtrackError", "Result", "RobotHand", "Tracker", "synth", "__version__"]
