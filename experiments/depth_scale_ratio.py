#!/usr/bin/env python3
"""Scale experiment: per-frame ratio of two eval_depth runs' network tip depths on the same frames
(the x2-translation model's per_frame.csv over the x1 model's), and the x2 model's tip AbsRel once
its depths are divided by 2 (it should be about as accurate as the x1 model if only the unit changed)."""
import csv, statistics, sys

if len(sys.argv) != 3:
    sys.exit("usage: depth_scale_ratio.py X1/per_frame.csv X2/per_frame.csv")
a = list(csv.DictReader(open(sys.argv[1])))
b = list(csv.DictReader(open(sys.argv[2])))
key = lambda x: (x.get("sequence", ""), x["frame"])
ok = lambda v: v not in ("nan", "")
by_key = {key(y): y for y in b}
if len(by_key) != len(b):
    sys.exit(f"{sys.argv[2]}: rows are not unique by (sequence, frame)")
rows = [(x, by_key[key(x)]) for x in a
        if key(x) in by_key and ok(x["net_tip_m"]) and ok(by_key[key(x)]["net_tip_m"])]
if not rows:
    sys.exit("no common frames with a network tip depth")
r = sorted(float(y["net_tip_m"]) / float(x["net_tip_m"]) for x, y in rows)
within = sum(1.8 <= v <= 2.2 for v in r) / len(r)
print(f"scale experiment: {len(r)} frames, tip depth ratio x2/x1 median {statistics.median(r):.3f}, "
      f"mean {statistics.mean(r):.3f}, std {statistics.pstdev(r):.3f}, "
      f"p5-p95 {r[int(0.05 * (len(r) - 1))]:.3f}-{r[int(0.95 * (len(r) - 1))]:.3f}, "
      f"{100 * within:.1f} % of frames within 2 +- 10 %")
gt = [(float(x["gt_tip_m"]), float(x["net_tip_m"]), float(y["net_tip_m"])) for x, y in rows
      if ok(x["gt_tip_m"]) and 0.04 <= float(x["gt_tip_m"]) <= 0.16]
if gt:
    rel = lambda d: statistics.mean(abs(p - g) / g for g, p in d)
    print(f"tip AbsRel on {len(gt)} frames in [0.04, 0.16] m: x1 {100 * rel([(g, p) for g, p, _ in gt]):.2f} %, "
          f"x2 halved {100 * rel([(g, q / 2) for g, _, q in gt]):.2f} %")
