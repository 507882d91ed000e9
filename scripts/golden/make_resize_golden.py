#!/usr/bin/python3
"""Golden network inputs (spec section 1) with OpenCV-Python: the RGB tensor (uint8 resize
INTER_LINEAR, /255, 1x3xHxW) and, given a 3xHxW normals .npy, the float32 resize.

  make_resize_golden.py --rgb I.png --width 1280 --height 704 --rgb-out R.npy
  make_resize_golden.py --normals N.npy --width 1280 --height 704 --normals-out M.npy
"""
import argparse
import sys

import cv2
import numpy as np


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rgb")
    ap.add_argument("--normals")
    ap.add_argument("--width", type=int, required=True)
    ap.add_argument("--height", type=int, required=True)
    ap.add_argument("--rgb-out")
    ap.add_argument("--normals-out")
    a = ap.parse_args()
    if a.rgb:
        bgr = cv2.imread(a.rgb, cv2.IMREAD_COLOR)
        if bgr is None:
            sys.exit(f"{a.rgb}: cannot read")
        rgb = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
        r = cv2.resize(rgb, (a.width, a.height), interpolation=cv2.INTER_LINEAR)
        t = (r.astype(np.float32) / np.float32(255)).transpose(2, 0, 1)[None]
        np.save(a.rgb_out, np.ascontiguousarray(t))
    if a.normals:
        n = np.load(a.normals).astype(np.float32).reshape(3, *np.load(a.normals).shape[-2:])
        r = cv2.resize(np.ascontiguousarray(n.transpose(1, 2, 0)), (a.width, a.height), interpolation=cv2.INTER_LINEAR)
        np.save(a.normals_out, np.ascontiguousarray(r.transpose(2, 0, 1)[None]))


if __name__ == "__main__":
    main()
