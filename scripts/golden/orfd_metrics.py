#!/usr/bin/python3
"""Independent NumPy + cv2 implementation of the published ORFD test protocol (spec section 5).

  orfd_metrics.py --pred PRED_DIR --gt GT_DIR [--protocol official|full|both] [--json OUT]

PRED_DIR: one 8-bit mask PNG per frame, <ts>.png, nonzero = traversable (0/1 class maps or the
0/255 class mask pictures), at the network's output size h4 x w4 (e.g. 176 x 320) or any size.
GT_DIR: searched recursively for <ts>_fillcolor.png (e.g. ROOT/testing). Label = blue > 200.
  official: label -> (w4, h4) INTER_NEAREST (the training loader), then label and prediction ->
            the gt's size (e.g. 1280x720) INTER_NEAREST; confusion over all pixels.
  full:     prediction -> the gt's size INTER_NEAREST, compared with the full-resolution label.
One confusion matrix [[TN, FP], [FN, TP]] (rows gt, columns prediction) summed over all frames,
then accuracy, precision, recall, F-score, IoU for class 1. A ratio whose denominator is 0 is
reported as 0 (the published code returns zeros for an empty matrix and NaN otherwise).
"""
import argparse
import json
import os
import sys

import cv2
import numpy as np


def confusion(label, pred):
    k = 2 * label.astype(np.int64).ravel() + pred.astype(np.int64).ravel()
    return np.bincount(k, minlength=4).reshape(2, 2)


def score(pred_mask, gt_bgr, protocol):
    label = (gt_bgr[:, :, 0] > 200).astype(np.uint8)   # cv2 loads BGR: blue is channel 0
    H, W = label.shape
    h4, w4 = pred_mask.shape
    pred = (pred_mask > 0).astype(np.uint8)
    pred_full = cv2.resize(pred, (W, H), interpolation=cv2.INTER_NEAREST)
    if protocol == "official":
        label = cv2.resize(label, (w4, h4), interpolation=cv2.INTER_NEAREST)
        label = cv2.resize(label, (W, H), interpolation=cv2.INTER_NEAREST)
    return confusion(label, pred_full)


def safe(n, d):
    return float(n) / float(d) if d != 0 else 0.0


def metrics(conf):
    tn, fp, fn, tp = (int(x) for x in conf.ravel())
    acc = safe(tp + tn, tn + fp + fn + tp)
    pre = safe(tp, tp + fp)
    rec = safe(tp, tp + fn)
    f = safe(2.0 * (rec * pre), rec + pre)
    iou = safe(tp, tp + fp + fn)
    return {"accuracy": acc, "precision": pre, "recall": rec, "f_score": f, "iou": iou,
            "confusion": [[tn, fp], [fn, tp]]}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--pred", required=True)
    ap.add_argument("--gt", required=True)
    ap.add_argument("--protocol", choices=["official", "full", "both"], default="official")
    ap.add_argument("--json")
    args = ap.parse_args()
    gts = {}
    for dirpath, _, files in os.walk(args.gt):
        for f in files:
            if f.endswith("_fillcolor.png"):
                gts[f[: -len("_fillcolor.png")]] = os.path.join(dirpath, f)
    preds = sorted(f for f in os.listdir(args.pred) if f.endswith(".png"))
    if not preds:
        sys.exit(f"{args.pred}: no prediction PNGs")
    protocols = ["official", "full"] if args.protocol == "both" else [args.protocol]
    conf = {p: np.zeros((2, 2), np.int64) for p in protocols}
    for f in preds:
        ts = f[:-4]
        if ts not in gts:
            sys.exit(f"{os.path.join(args.pred, f)}: no {ts}_fillcolor.png under {args.gt}")
        pred = cv2.imread(os.path.join(args.pred, f), cv2.IMREAD_UNCHANGED)
        gt = cv2.imread(gts[ts], cv2.IMREAD_COLOR)
        if pred is None or pred.dtype != np.uint8 or gt is None:
            sys.exit(f"cannot read {f} (8-bit mask) or its gt {gts[ts]}")
        if pred.ndim == 3:
            pred = pred[:, :, 0]
        for p in protocols:
            conf[p] += score(pred, gt, p)
    out = {p: dict(metrics(conf[p]), frames=len(preds)) for p in protocols}
    text = json.dumps(out, indent=2)
    print(text)
    if args.json:
        with open(args.json, "w") as fh:
            fh.write(text + "\n")


if __name__ == "__main__":
    main()
