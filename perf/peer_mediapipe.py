#!/usr/bin/env python3
"""The peer benchmark: MediaPipe Hands on both views of a stereo sequence, its 21 landmarks
triangulated with the sequence's calibration, timed; then `handtrack track` on the same
frames in the same invocation; both frame rates and their ratio printed, with the share of
frames where MediaPipe finds the hand beside it. A ratio counts where the peer tracks (finds
the hand on at least 90 % of the frames, as a user's hand in view is tracked frame to
frame): on the others it runs its palm detector on every frame, at its slowest, and the
ratio flatters handtrack. The CPU (model, cores, vector width) and handtrack's OpenCL device
head the report: machines of one kind differ (MediaPipe's XNNPACK uses AVX-512 where it is).

A sequence is a folder with left/ and right/ PNG frames and calib.yml (a synthetic one, with
truth.jsonl), or one with left.mp4, right.mp4 and calib.yml (a recording such as
tests/data/real_webcam_pair): there handtrack's valid share and keypoint distance are
measured against this run's MediaPipe-stereo.

Run it through perf/peer_benchmark.sh, which makes the virtual environment. MediaPipe is
the legacy `solutions.hands` graph of mediapipe==0.10.14, whose models ship in the wheel
(nothing is downloaded at run time), model_complexity=1, tracking mode (one graph per view,
so each view is tracked from its own last frame, as a user running it live would).

Both runs decode the PNG frames themselves and are timed from the first frame read to the
last estimate written (model loading and OpenCL set-up are reported apart). MediaPipe's
keypoints are written as JSON Lines in the project's format (keypoints_mm only, no state),
so `handtrack eval` scores them against a synthetic sequence's truth.jsonl.
"""
import argparse
import json
import os
import re
import subprocess
import sys
import time

import cv2
import numpy as np

import real_clip  # beside this file


# The share of frames on which MediaPipe must find the hand for a ratio to count (issue 38).
PEER_TRACKS = 0.9


def read_calibration(path):
    """The project's calib.yml (DESIGN.md): M1 D1 M2 D2 R T, T in mm."""
    fs = cv2.FileStorage(path, cv2.FILE_STORAGE_READ)
    if not fs.isOpened():
        sys.exit(f"peer benchmark: {path}: cannot open the calibration")
    cal = {}
    for key in ("M1", "D1", "M2", "D2", "R", "T"):
        node = fs.getNode(key)
        if node.empty():
            sys.exit(f"peer benchmark: {path}: key '{key}' missing")
        cal[key] = node.mat().astype(np.float64)
    fs.release()
    return cal


def is_video_pair(seq):
    return os.path.isfile(os.path.join(seq, "left.mp4")) and os.path.isfile(os.path.join(seq, "right.mp4"))


def frame_count(seq):
    if is_video_pair(seq):
        counts = []
        for side in ("left", "right"):
            cap = cv2.VideoCapture(os.path.join(seq, f"{side}.mp4"))
            if not cap.isOpened():
                sys.exit(f"peer benchmark: {seq}/{side}.mp4: cannot open the video")
            n = 0
            while cap.grab():
                n += 1
            counts.append(n)
        return min(counts)
    names = [n for n in os.listdir(os.path.join(seq, "left")) if re.fullmatch(r"\d+\.png", n)]
    return max(int(n[:-4]) for n in names) + 1 if names else 0


def stereo_frames(seq, frames):
    """Yields (left, right) BGR images: decoded from the two videos or read from the PNGs."""
    if is_video_pair(seq):
        caps = [cv2.VideoCapture(os.path.join(seq, f"{side}.mp4")) for side in ("left", "right")]
        for f in range(frames):
            views = []
            for side, cap in zip(("left", "right"), caps):
                ok, img = cap.read()
                if not ok:
                    sys.exit(f"peer benchmark: {seq}/{side}.mp4: frame {f} unreadable")
                views.append(img)
            yield views
        return
    for f in range(frames):
        views = []
        for side in ("left", "right"):
            img = cv2.imread(os.path.join(seq, side, f"{f:06d}.png"), cv2.IMREAD_COLOR)
            if img is None:
                sys.exit(f"peer benchmark: {seq}/{side}/{f:06d}.png: unreadable")
            views.append(img)
        yield views


def handtrack_input(seq):
    if is_video_pair(seq):
        return ["--left", os.path.join(seq, "left.mp4"), "--right", os.path.join(seq, "right.mp4"),
                "--calib", os.path.join(seq, "calib.yml")]
    return ["--sequence", seq]


def cpu_description():
    """The CPU model, its cores and its widest vector unit (from /proc/cpuinfo)."""
    info, flags = {}, set()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                key, _, value = line.partition(":")
                key = key.strip()
                if key == "flags" and not flags:
                    flags = set(value.split())
                elif key in ("model name", "cpu family", "model") and key not in info:
                    info[key] = value.strip()
    except OSError:
        pass
    # A VM may name only the vendor ("AMD EPYC"): the family and model numbers tell its generation.
    model = info.get("model name", "unknown CPU")
    if "cpu family" in info and "model" in info:
        model += f" (family {info['cpu family']}, model {info['model']})"
    width = ("AVX-512 (512-bit)" if "avx512f" in flags else "AVX2 (256-bit)" if "avx2" in flags
             else "SSE (128-bit)" if "sse2" in flags else "vector width unknown")
    return f"{model}, {os.cpu_count()} cores, {width}"


def pixels(result, width, height):
    """The first hand's 21 landmarks in pixels, or None when MediaPipe found no hand."""
    if not result.multi_hand_landmarks:
        return None
    lm = result.multi_hand_landmarks[0].landmark
    return np.array([[p.x * width, p.y * height] for p in lm], dtype=np.float64)


def triangulate(cal, left_px, right_px):
    """Landmarks (21 x 2 pixels per view) to mm in the left camera frame."""
    lu = cv2.undistortPoints(left_px.reshape(-1, 1, 2), cal["M1"], cal["D1"]).reshape(-1, 2)
    ru = cv2.undistortPoints(right_px.reshape(-1, 1, 2), cal["M2"], cal["D2"]).reshape(-1, 2)
    p1 = np.hstack([np.eye(3), np.zeros((3, 1))])
    p2 = np.hstack([cal["R"], cal["T"].reshape(3, 1)])
    x = cv2.triangulatePoints(p1, p2, lu.T, ru.T)
    return (x[:3] / x[3]).T


def run_mediapipe(seq, frames, out_path):
    import mediapipe as mp  # imported here: the handtrack half needs no MediaPipe

    cal = read_calibration(os.path.join(seq, "calib.yml"))
    t_load = time.perf_counter()
    graphs = [mp.solutions.hands.Hands(static_image_mode=False, max_num_hands=1,
                                       model_complexity=1, min_detection_confidence=0.5,
                                       min_tracking_confidence=0.5) for _ in range(2)]
    load_s = time.perf_counter() - t_load
    latencies, found, first_found_ms = [], 0, None
    start = time.perf_counter()
    with open(out_path, "w") as out:
        frames_in = stereo_frames(seq, frames)
        for f in range(frames):
            t0 = time.perf_counter()
            views = next(frames_in)
            px = []
            for graph, img in zip(graphs, views):
                rgb = cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
                px.append(pixels(graph.process(rgb), img.shape[1], img.shape[0]))
            line = {"frame": f, "valid": px[0] is not None and px[1] is not None}
            if line["valid"]:
                line["keypoints_mm"] = triangulate(cal, px[0], px[1]).tolist()
                found += 1
                if first_found_ms is None:
                    first_found_ms = (time.perf_counter() - start) * 1000
            else:
                line["keypoints_mm"] = [[0.0, 0.0, 0.0]] * 21
            out.write(json.dumps(line) + "\n")
            latencies.append((time.perf_counter() - t0) * 1000)
    seconds = time.perf_counter() - start
    for g in graphs:
        g.close()
    return {"fps": frames / seconds, "seconds": seconds, "frames": frames, "found": found,
            "load_s": load_s, "first_found_ms": first_found_ms,
            "p50_ms": float(np.percentile(latencies, 50)), "p95_ms": float(np.percentile(latencies, 95))}


def run_handtrack(binary, seq, frames, out_path, extra):
    cmd = [binary, "track", *handtrack_input(seq), "--out", out_path, "--max-frames", str(frames),
           "--no-progress", "--timings", *extra]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        sys.exit(f"peer benchmark: {' '.join(cmd)} failed:\n{p.stderr}")
    def grab(pattern):
        m = re.search(pattern, p.stderr)
        return float(m.group(1)) if m else None
    device = re.search(r"with \d+ particles on (.+?): [0-9.]+ frames/s", p.stderr)
    return {"fps": grab(r"([0-9.]+) frames/s"), "p50_ms": grab(r"p50 ([0-9.]+) ms"),
            "p95_ms": grab(r"p95 ([0-9.]+) ms"), "first_valid_ms": grab(r"first valid estimate ([0-9.]+) ms"),
            "first_valid_since_start_ms": grab(r"([0-9.]+) ms after the program started"),
            "setup_ms": grab(r"setup before it ([0-9.]+) ms"), "process_s": wall,
            "device": device.group(1) if device else None,
            "log": p.stderr}


def mean_keypoint_error(binary, seq, estimate):
    truth = os.path.join(seq, "truth.jsonl")
    if not os.path.exists(truth):
        return None
    p = subprocess.run([binary, "eval", "--truth", truth, "--estimate", estimate],
                       capture_output=True, text=True)
    m = re.search(r"all \(0-20\)\s+\d+\s+([0-9.]+)", p.stdout)
    return float(m.group(1)) if m else None


def agreement(peer_out, estimate):
    """On a recording (no truth): handtrack's valid share of the frames where MediaPipe found
    the hand, and the median of the mean keypoint distance between them there (mm), as
    perf/real_clip.py scores it."""
    found, _, dist = real_clip.agreement(real_clip.read(peer_out), real_clip.read(estimate))
    return {"valid_where_found": len(dist) / max(1, len(found)),
            "median_distance_mm": float(np.median(dist)) if dist else None}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("sequences", nargs="+", help="stereo sequence folders (left/, right/, calib.yml)")
    ap.add_argument("--handtrack", default="build/handtrack", help="the handtrack binary")
    ap.add_argument("--frames", type=int, default=0, help="frames of each sequence (0: all)")
    ap.add_argument("--out", default="build/peer", help="folder for both runs' JSON Lines")
    ap.add_argument("--json", help="also write the figures as JSON to this file")
    ap.add_argument("--rounds", type=int, default=3,
                    help="runs of each, alternating which goes first (this kind of VM drifts by "
                         "tens of percent within minutes); figures are the median round")
    ap.epilog = "Options after -- go to handtrack track (e.g. -- --config FILE)."
    argv = sys.argv[1:]
    cut = argv.index("--") if "--" in argv else len(argv)
    a = ap.parse_args(argv[:cut])
    extra = argv[cut + 1:]
    os.makedirs(a.out, exist_ok=True)
    cpu = cpu_description()
    print(f"CPU: {cpu}")
    report = []
    for seq in a.sequences:
        n = frame_count(seq)
        frames = min(n, a.frames) if a.frames > 0 else n
        name = os.path.basename(os.path.normpath(seq))
        mp_out = os.path.join(a.out, f"{name}.mediapipe.jsonl")
        ht_out = os.path.join(a.out, f"{name}.handtrack.jsonl")
        mps, hts = [], []
        for r in range(max(1, a.rounds)):
            # Round by round the other goes first, so a drift of the machine's speed does not
            # always favour the same one.
            if r % 2 == 0:
                mps.append(run_mediapipe(seq, frames, mp_out))
                hts.append(run_handtrack(a.handtrack, seq, frames, ht_out, extra))
            else:
                hts.append(run_handtrack(a.handtrack, seq, frames, ht_out, extra))
                mps.append(run_mediapipe(seq, frames, mp_out))
        ratios = [h["fps"] / m["fps"] if m["fps"] > 0 and h["fps"] else 0.0 for m, h in zip(mps, hts)]
        median = sorted(range(len(ratios)), key=lambda i: ratios[i])[len(ratios) // 2]
        mp, ht, ratio = mps[median], hts[median], ratios[median]
        mp["keypoint_error_mm"] = mean_keypoint_error(a.handtrack, seq, mp_out)
        ht["keypoint_error_mm"] = mean_keypoint_error(a.handtrack, seq, ht_out)
        if mp["keypoint_error_mm"] is None:
            ht.update(agreement(mp_out, ht_out))
        found = mp["found"] / max(1, frames)
        tracks = found >= PEER_TRACKS
        print(f"{name}: {frames} stereo frames, {len(ratios)} rounds (the median round's figures); "
              f"handtrack on {ht['device'] or 'its default backend'}")
        print(f"  MediaPipe Hands x2 + triangulation: {mp['fps']:.2f} frames/s, p50 {mp['p50_ms']:.1f} ms, "
              f"p95 {mp['p95_ms']:.1f} ms; hand in both views on {mp['found']} frames; "
              f"models loaded in {mp['load_s']:.2f} s"
              + (f"; keypoint error {mp['keypoint_error_mm']:.1f} mm" if mp["keypoint_error_mm"] else ""))
        print(f"  handtrack track:                    {ht['fps']:.2f} frames/s, p50 {ht['p50_ms']:.1f} ms, "
              f"p95 {ht['p95_ms']:.1f} ms; first valid estimate {ht['first_valid_ms']:.0f} ms after the first "
              f"frame, {ht['first_valid_since_start_ms']:.0f} ms after the program started (set-up {ht['setup_ms']:.0f} ms)"
              + (f"; keypoint error {ht['keypoint_error_mm']:.1f} mm" if ht["keypoint_error_mm"] else ""))
        if ht.get("median_distance_mm") is not None:
            print(f"  handtrack against MediaPipe-stereo: valid on {100 * ht['valid_where_found']:.1f} % of the frames "
                  f"where MediaPipe finds the hand, median keypoint distance {ht['median_distance_mm']:.1f} mm")
        print(f"  handtrack / MediaPipe frame rate: {ratio:.2f}x with MediaPipe finding the hand on {100 * found:.0f} % "
              f"of frames ({'the peer tracks' if tracks else 'the peer mostly searches: not a peer comparison'}) "
              "(rounds: " + ", ".join(f"{m['fps']:.2f} vs {h['fps']:.2f} = {q:.2f}x" for m, h, q in zip(mps, hts, ratios)) + ")")
        for h in hts:
            h.pop("log")
        report.append({"sequence": seq, "frames": frames, "cpu": cpu, "mediapipe": mp, "handtrack": ht, "ratio": ratio,
                       "mediapipe_found_share": found, "peer_tracks": tracks,
                       "rounds": [{"mediapipe_fps": m["fps"], "handtrack_fps": h["fps"], "ratio": q}
                                  for m, h, q in zip(mps, hts, ratios)]})
    tracked = [r for r in report if r["peer_tracks"]]
    print(f"where the peer tracks (MediaPipe finds the hand on >= {100 * PEER_TRACKS:.0f} % of frames), on {cpu}: "
          + (", ".join(f"{os.path.basename(os.path.normpath(r['sequence']))} {r['ratio']:.2f}x" for r in tracked)
             if tracked else "no sequence"))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(report, f, indent=2)


if __name__ == "__main__":
    main()
