#!/usr/bin/python3
"""Checks a merged sharded evaluation against the unsharded run (tests/cluster/test_*.sh): the
merged confusion matrix and the five metrics equal the single run's exactly, the frame counts
agree, and -- independently of `offnet merge`'s own sum -- the shards' confusions add up to the
single run's, each shard having scored something.

  compare_merged.py NAME SINGLE.json MERGED.json SHARD.json...     exit 1 on any mismatch
"""
import json
import sys


def main():
    name, single_path, merged_path, shard_paths = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4:]
    single = json.load(open(single_path))
    merged = json.load(open(merged_path))
    errors = []
    if merged.get("confusion") != single.get("confusion"):
        errors.append(f"confusion: merged {merged.get('confusion')} != unsharded {single.get('confusion')}")
    for key in ("accuracy", "precision", "recall", "f_score", "iou", "frames"):
        if key not in merged or key not in single:
            errors.append(f"{key}: missing (merged has it: {key in merged}, unsharded: {key in single})")
        elif merged[key] != single[key]:
            errors.append(f"{key}: merged {merged[key]!r} != unsharded {single[key]!r}")
    total = [[0, 0], [0, 0]]
    for p in shard_paths:
        c = json.load(open(p))["confusion"]
        if sum(map(sum, c)) == 0:
            errors.append(f"{p}: scored no pixels (expected every shard to get frames)")
        total = [[total[r][k] + c[r][k] for k in range(2)] for r in range(2)]
    if total != single.get("confusion"):
        errors.append(f"sum of shard confusions {total} != unsharded {single.get('confusion')}")
    if errors:
        print(f"{name}: mismatch between merged and unsharded results:", file=sys.stderr)
        for e in errors:
            print("  " + e, file=sys.stderr)
        sys.exit(1)
    print(f"{name}: merged == unsharded: confusion {single['confusion']}, "
          f"F-score {single['f_score']}, IoU {single['iou']}")


if __name__ == "__main__":
    main()
