"""The Python module against the command it wraps: the same lines for the same frames and
seed, clear errors on bad input, a tracker that survives them, and the examples."""
import json
import os
import subprocess
import sys
import threading

import cv2
import numpy as np
import pytest

import handtrack

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CLIP = os.path.join(ROOT, "tests", "data", "real_webcam_pair")
CLI = os.environ.get("HANDTRACK_BIN", os.path.join(ROOT, "build", "handtrack"))


@pytest.fixture(scope="module")
def sequence(tmp_path_factory):
    """A 12-frame cluttered render with ground truth."""
    out = tmp_path_factory.mktemp("seq")
    assert handtrack.synth.write_sequence(str(out), frames=12, seed=2, background="clutter", noise=3) == 12
    return str(out)


def frames(seq, i):
    return [cv2.imread(os.path.join(seq, view, "%06d.png" % i)) for view in ("left", "right")]


def cli_lines(args):
    run = subprocess.run([CLI, "track", "--no-progress", *args], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    return run


def test_version():
    assert handtrack.__version__.count(".") == 2


def test_the_same_lines_as_the_command(sequence, tmp_path):
    out = tmp_path / "cli.jsonl"
    cli_lines(["--sequence", sequence, "--backend", "cpu", "--seed", "3", "--particles", "600", "--out", str(out)])
    expected = out.read_text().splitlines()
    tracker = handtrack.Tracker(calib=os.path.join(sequence, "calib.yml"), backend="cpu", seed=3, particles=600)
    got = [tracker.track(*frames(sequence, i)) for i in range(12)]
    assert [r.json for r in got] == expected
    assert any(r.valid for r in got)
    for r, line in zip(got, expected):
        record = json.loads(line)
        assert r.keypoints.shape == (21, 3) and r.keypoints.dtype == np.float64
        assert np.array_equal(r.keypoints, np.array(record["keypoints_mm"]))
        assert r.angles == record["state"]
        assert r.valid == record["valid"] and r.reason == record.get("invalid_reason", "")
        assert set(r.timings) >= {"rating", "cue_images", "total"} and r.timings["total"] > 0
    assert tracker.frames == 12


def test_the_robot_mapping_and_the_calibration(sequence, tmp_path):
    tracker = handtrack.Tracker(calib=os.path.join(sequence, "calib.yml"), backend="cpu", particles=300)
    result = tracker.track(*frames(sequence, 0))
    assert result.valid, result.reason
    gifu = handtrack.RobotHand()
    assert gifu.name == "gifu_hand3" and len(gifu.joint_names) == 20
    assert gifu.map(result) == result.robot_joints
    allegro = handtrack.RobotHand(os.path.join(ROOT, "config", "allegro_hand.yml"))
    assert set(allegro.map(result)) == set(allegro.joint_names) != set(gifu.joint_names)
    calib = handtrack.Calibration.load(os.path.join(sequence, "calib.yml"))
    calib.save(str(tmp_path / "again.yml"))
    again = handtrack.Calibration.load(str(tmp_path / "again.yml"))
    assert again.image_size == calib.image_size == (640, 480)
    assert again.baseline_mm == pytest.approx(calib.baseline_mm)


def test_bad_input_says_what_is_wrong_and_the_tracker_goes_on(sequence):
    tracker = handtrack.Tracker(calib=os.path.join(sequence, "calib.yml"), backend="cpu", particles=300)
    left, right = frames(sequence, 0)
    with pytest.raises(handtrack.HandtrackError, match="uint8"):
        tracker.track(left.astype(np.float32), right)
    with pytest.raises(handtrack.HandtrackError, match="shape"):
        tracker.track(left[:, :, 0], right)
    with pytest.raises(handtrack.HandtrackError, match="left image is 640x480 but right image is 320x480"):
        tracker.track(left, np.ascontiguousarray(right[:, :320]))
    with pytest.raises(handtrack.HandtrackError, match="calibration is for 640x480"):
        tracker.track(np.zeros((240, 320, 3), np.uint8), np.zeros((240, 320, 3), np.uint8))
    with pytest.raises(handtrack.HandtrackError, match="C-contiguous"):
        tracker.track(left[:, ::-1], right)
    assert tracker.frames == 0
    assert tracker.track(left, right).valid
    with pytest.raises(handtrack.HandtrackError, match="no-such.yml"):
        handtrack.Tracker(calib="/no-such-dir/no-such.yml")
    with pytest.raises(handtrack.HandtrackError, match="hand"):
        handtrack.Tracker(calib=os.path.join(sequence, "calib.yml"), hand="middle")


def test_an_unknown_config_key_is_named(sequence, tmp_path):
    config = tmp_path / "tracker.yml"
    config.write_text("%YAML:1.0\n---\nfilter:\n  particle: 100\n")
    with pytest.raises(handtrack.HandtrackError, match="filter.particle"):
        handtrack.Tracker(calib=os.path.join(sequence, "calib.yml"), config=str(config))


def test_two_threads_share_a_tracker_in_turns(sequence):
    tracker = handtrack.Tracker(calib=os.path.join(sequence, "calib.yml"), backend="cpu", particles=300)
    results, errors = [], []

    def work(first):
        try:
            for i in range(first, 12, 2):
                results.append(tracker.track(*frames(sequence, i)).frame)
        except Exception as e:  # noqa: BLE001 -- the test reports any
            errors.append(e)

    threads = [threading.Thread(target=work, args=(k,)) for k in (0, 1)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    assert sorted(results) == list(range(12)) and tracker.frames == 12


def test_other_threads_run_while_a_frame_is_tracked(sequence):
    tracker = handtrack.Tracker(calib=os.path.join(sequence, "calib.yml"), backend="cpu", particles=3000)
    spins, stop = [0], threading.Event()

    def spin():
        while not stop.is_set():
            spins[0] += 1

    spinner = threading.Thread(target=spin)
    spinner.start()
    try:
        before = spins[0]
        tracker.track(*frames(sequence, 0))  # hundreds of ms: the hand found with 3000 particles
        during = spins[0] - before
    finally:
        stop.set()
        spinner.join()
    assert during > 1000, "the GIL was held while tracking"


def test_the_clip_example_prints_what_the_command_writes(tmp_path):
    out = tmp_path / "clip.jsonl"
    cli_lines(["--left", os.path.join(CLIP, "left.mp4"), "--right", os.path.join(CLIP, "right.mp4"),
               "--calib", os.path.join(CLIP, "calib.yml"), "--backend", "cpu", "--max-frames", "40",
               "--out", str(out)])
    expected = {r["frame"]: r["keypoints_mm"] for r in map(json.loads, out.read_text().splitlines()) if r["valid"]}
    run = subprocess.run([sys.executable, os.path.join(ROOT, "examples", "track_clip.py"), CLIP,
                          "--backend", "cpu", "--max-frames", "40"], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    printed = {r["frame"]: r["keypoints_mm"] for r in map(json.loads, run.stdout.splitlines())}
    assert len(expected) >= 10
    assert printed == expected


def test_the_camera_example_says_which_camera_it_cannot_open():
    run = subprocess.run([sys.executable, os.path.join(ROOT, "examples", "live_cameras.py"),
                          "--calib", os.path.join(CLIP, "calib.yml"), "--cameras", "97", "98"],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 1
    assert "cannot open camera 97" in run.stderr
