#!/usr/bin/env python3
"""The soak (perf/soak.sh): a long `handtrack track` run, watched from outside.

Renders a short synthetic sequence once, lays out a long one that plays it forwards and
backwards (symbolic links, so the motion stays continuous and nothing is re-rendered),
tracks it, and samples the process's resident memory and the lines written every second.
Then checks that every line is whole JSON with only finite numbers, one per frame, that
resident memory after the warm-up stays within a bound, and reports the frame rate per
window of frames. Exit status 1 when a check fails.
"""
import argparse
import json
import math
import os
import subprocess
import sys
import time


def layout(base, seq, frames, base_frames):
    """seq/left|right/NNNNNN.png -> base frames 0..n-1, n-2..1, 0.. (ping-pong)."""
    period = 2 * (base_frames - 1)
    for view in ("left", "right"):
        os.makedirs(os.path.join(seq, view), exist_ok=True)
        for i in range(frames):
            k = i % period
            src = k if k < base_frames else period - k
            link = os.path.join(seq, view, "%06d.png" % i)
            target = os.path.abspath(os.path.join(base, view, "%06d.png" % src))
            if os.path.lexists(link):
                os.remove(link)
            os.symlink(target, link)
    calib = os.path.join(seq, "calib.yml")
    if os.path.lexists(calib):
        os.remove(calib)
    os.symlink(os.path.abspath(os.path.join(base, "calib.yml")), calib)


def rss_kib(pid):
    try:
        with open("/proc/%d/status" % pid) as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
    except OSError:
        pass
    return None


def count_lines(path):
    try:
        with open(path, "rb") as f:
            return sum(1 for _ in f)
    except OSError:
        return 0


def reject_constant(name):
    raise ValueError("non-finite number %s" % name)


def finite(value):
    if isinstance(value, float):
        return math.isfinite(value)
    if isinstance(value, dict):
        return all(finite(v) for v in value.values())
    if isinstance(value, list):
        return all(finite(v) for v in value)
    return True


def check_lines(path, frames):
    problems, valid = [], 0
    with open(path, "rb") as f:
        lines = f.read().split(b"\n")
    if lines and lines[-1] == b"":
        lines.pop()
    else:
        problems.append("the last line has no newline")
    for n, raw in enumerate(lines):
        try:
            rec = json.loads(raw, parse_constant=reject_constant)
        except ValueError as e:
            problems.append("line %d: %s" % (n + 1, e))
            continue
        if not finite(rec):
            problems.append("line %d: a number is not finite" % (n + 1))
        valid += 1 if rec.get("valid") else 0
    if len(lines) != frames:
        problems.append("%d lines for %d frames" % (len(lines), frames))
    return len(lines), valid, problems


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--handtrack", default="build/handtrack")
    ap.add_argument("--work", default="build/soak")
    ap.add_argument("--frames", type=int, default=10000)
    ap.add_argument("--base-frames", type=int, default=300)
    ap.add_argument("--warmup", type=int, default=500, help="frames before memory is judged")
    ap.add_argument("--window", type=int, default=1000, help="frames per frame-rate window")
    ap.add_argument("--rss-bound", type=float, default=0.05, help="allowed growth after warm-up")
    ap.add_argument("--json", help="also write the figures here")
    ap.add_argument("track_args", nargs="*", help="more `handtrack track` options (after --)")
    a = ap.parse_args()

    base = os.path.join(a.work, "base")
    seq = os.path.join(a.work, "seq")
    out = os.path.join(a.work, "out.jsonl")
    if not os.path.exists(os.path.join(base, "truth.jsonl")):
        subprocess.run([a.handtrack, "synth", "--out", base, "--frames", str(a.base_frames),
                        "--motion", "transitions", "--background", "clutter", "--noise", "3",
                        "--seed", "11"], check=True)
    layout(base, seq, a.frames, a.base_frames)

    cmd = [a.handtrack, "track", "--sequence", seq, "--out", out, "--no-progress"] + a.track_args
    log = open(os.path.join(a.work, "track.log"), "w")
    start = time.monotonic()
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)
    samples = []  # (seconds, lines written, resident KiB)
    while proc.poll() is None:
        time.sleep(1.0)
        kib = rss_kib(proc.pid)
        if kib is not None:
            samples.append((time.monotonic() - start, count_lines(out), kib))
    rc = proc.wait()
    log.close()

    lines, valid, problems = check_lines(out, a.frames)
    if rc != 0:
        problems.insert(0, "track exited %d (see %s)" % (rc, log.name))
    warm = [s for s in samples if s[1] >= a.warmup]
    rss = [s[2] for s in warm] or [0]
    growth = (max(rss) - rss[0]) / rss[0] if rss[0] else 0.0
    if growth > a.rss_bound:
        problems.append("resident memory grew %.1f %% after the warm-up (bound %.0f %%)"
                        % (100 * growth, 100 * a.rss_bound))
    windows = []
    for lo in range(0, a.frames, a.window):
        inside = [s for s in samples if lo <= s[1] <= lo + a.window]
        if len(inside) >= 2 and inside[-1][1] > inside[0][1]:
            windows.append((inside[-1][1] - inside[0][1]) / (inside[-1][0] - inside[0][0]))
    figures = {
        "frames": a.frames, "lines": lines, "valid_lines": valid,
        "wall_s": samples[-1][0] if samples else 0.0,
        "rss_after_warmup_kib": rss[0], "rss_max_kib": max(rss), "rss_last_kib": rss[-1],
        "rss_growth": growth, "fps_windows": windows, "problems": problems,
    }
    print("soak: %d frames, %d lines (%d valid), %.0f s" %
          (a.frames, lines, valid, figures["wall_s"]))
    print("soak: resident memory after %d frames %.1f MiB, at most %.1f MiB, at the end %.1f MiB "
          "(growth %.2f %%)" % (a.warmup, rss[0] / 1024, max(rss) / 1024, rss[-1] / 1024,
                               100 * growth))
    if windows:
        print("soak: frames/s per %d frames: %s (min %.2f, max %.2f)" %
              (a.window, " ".join("%.2f" % w for w in windows), min(windows), max(windows)))
    for p in problems[:20]:
        print("soak: FAILED: " + p)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(figures, f, indent=1)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
