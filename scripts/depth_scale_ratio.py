#!/usr/bin/env python3
"""Scale experiment: per-frame ratio of two eval_depth runs' network tip depths on the same frames
(the x2-translation model's per_frame.csv over the x1 model's)."""
import csv, statistics, sys

if len(sys.argv) != 3:
    sys.exit("usage: depth_scale_ratio.py X1/per_frame.csv X2/per_frame.csv")
a = list(csv.DictReader(open(sys.argv[1])))
b = list(csv.DictReader(open(sys.argv[2])))
r = [float(y["net_tip_m"]) / float(x["net_tip_m"]) for x, y in zip(a, b)
     if x["frame"] == y["frame"] and x["net_tip_m"] not in ("nan", "") and y["net_tip_m"] not in ("nan", "")]
if not r:
    sys.exit("no common frames with a network tip depth")
print(f"scale experiment: {len(r)} frames, tip depth ratio x2/x1 median {statistics.median(r):.3f}, "
      f"mean {statistics.mean(r):.3f}, std {statistics.pstdev(r):.3f}")
