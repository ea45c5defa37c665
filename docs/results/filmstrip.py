"""A film strip (frames side by side) from a video, for the README's picture.

    dextgen render --checkpoint docs/results/parallel_jaw_cube_s0 --out cube.mp4 --episodes 2 --seed 3
    python docs/results/filmstrip.py cube.mp4 --frames 0 12 22 35 49 --out docs/images/cube_policy.png
"""

from __future__ import annotations

import argparse

import imageio
import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("video")
    ap.add_argument("--frames", type=int, nargs="+", required=True, help="frame indices, left to right")
    ap.add_argument("--out", required=True)
    ap.add_argument("--crop", type=float, nargs=2, default=(0.0, 0.92),
                    help="keep this band of the height (fractions, top to bottom)")
    ap.add_argument("--scale", type=int, default=2, help="keep every n-th pixel")
    a = ap.parse_args()
    frames = [f for f in imageio.get_reader(a.video)]  # (list() asks the reader its length: inf)
    bad = [i for i in a.frames if not 0 <= i < len(frames)]
    if bad:
        raise SystemExit(f"{a.video} has {len(frames)} frames; no frame {bad}")
    h = frames[0].shape[0]
    top, bottom = int(a.crop[0] * h), int(a.crop[1] * h)
    strip = np.concatenate([frames[i][top:bottom:a.scale, ::a.scale] for i in a.frames], axis=1)
    imageio.imwrite(a.out, strip)
    print(f"wrote {a.out} ({strip.shape[1]}x{strip.shape[0]})")


if __name__ == "__main__":
    main()
