#!/usr/bin/env -S /usr/bin/python3
"""scripts/animate_trajectories.py on a tiny `fizzy evaluate --trajectories` run: a GIF
(Pillow) and an MP4 (ffmpeg) with the frames asked for, in which the balls move; bad
input exits 2 with one line and writes nothing. Short clips (--max-seconds) keep it fast.

  animation_test.py --fizzy build/apps/fizzy --script scripts/animate_trajectories.py
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile

from PIL import Image, ImageChops

MIN_CHANGED_PIXELS = 20  # a ball that rolled for 1.5 s has moved well over this


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--fizzy", required=True)
    ap.add_argument("--script", required=True)
    args = ap.parse_args()
    failures = []

    def check(ok, what):
        print(("ok   " if ok else "FAIL ") + what)
        if not ok:
            failures.append(what)

    work = tempfile.mkdtemp(prefix="fizzy_anim_")
    try:
        csv = os.path.join(work, "t.csv")
        subprocess.run([args.fizzy, "evaluate", "--goals", "2", "--trials", "1", "--seed", "2",
                        "--trajectories", csv], check=True, capture_output=True)
        script = ["/usr/bin/python3", args.script]
        clip = ["--max-seconds", "1.5", "--fps", "4", "--speed", "1", "--geometry", "0.1,0.0136,0.0248,0.0316"]
        gif = os.path.join(work, "a.gif")
        r = subprocess.run(script + [csv, csv, "--label", "left", "--label", "right", "--out", gif] + clip,
                           capture_output=True, text=True)
        check(r.returncode == 0, "GIF written" + (": " + r.stderr.strip() if r.returncode else ""))
        if r.returncode == 0:
            im = Image.open(gif)
            check(im.n_frames == 7, f"GIF has 1.5 s x 4 fps + 1 = 7 frames ({im.n_frames})")
            first = im.convert("RGB")
            im.seek(im.n_frames - 1)
            last = im.convert("RGB")
            changed = sum(1 for v in ImageChops.difference(first, last).convert("L").getdata() if v > 40)
            check(changed > MIN_CHANGED_PIXELS, f"balls move between the first and the last frame ({changed} px)")
        check(not [f for f in os.listdir(work) if ".tmp" in f], "no temporary file left")
        mp4 = os.path.join(work, "a.mp4")
        r = subprocess.run(script + [csv, "--title", "VMC", "--out", mp4] + clip, capture_output=True, text=True)
        check(r.returncode == 0, "MP4 written" + (": " + r.stderr.strip() if r.returncode else ""))
        if r.returncode == 0:
            probe = subprocess.run(["ffprobe", "-v", "error", "-count_frames", "-select_streams", "v:0",
                                    "-show_entries", "stream=nb_read_frames,codec_name", "-of", "json", mp4],
                                   capture_output=True, text=True, check=True)
            stream = json.loads(probe.stdout)["streams"][0]
            check(int(stream["nb_read_frames"]) == 7, f"MP4 has 7 frames ({stream})")
        # Bad input: one line on stderr, exit 2, nothing written.
        bad_csv = os.path.join(work, "paths.csv")
        with open(bad_csv, "w") as f:
            f.write("trial,goal,success,target_x,target_y,tick,t,x,y\n0,0,1,1,1,0,0,0,0\n")
        out = os.path.join(work, "bad.gif")
        for what, argv in [("path-only CSV", [bad_csv, "--out", out]),
                           ("missing CSV", [os.path.join(work, "none.csv"), "--out", out]),
                           ("wrong extension", [csv, "--out", os.path.join(work, "bad.png")]),
                           ("bad geometry", [csv, "--out", out, "--geometry", "0.1,0,0.2,0.03"]),
                           ("labels per CSV", [csv, csv, "--out", out, "--label", "a", "--label", "b",
                                               "--label", "c"])]:
            r = subprocess.run(script + argv, capture_output=True, text=True)
            check(r.returncode == 2 and r.stderr.count("\n") == 1 and not os.path.exists(out)
                  and not os.path.exists(os.path.join(work, "bad.png")),
                  f"{what}: exit 2, one line ({r.returncode}: {r.stderr.strip()})")
    finally:
        shutil.rmtree(work, ignore_errors=True)
    if failures:
        print(f"{len(failures)} check(s) failed")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
