#!/usr/bin/python3
"""Paired comparison of two models scored by eval_depth on the same frames: the difference of
their tip AbsRel (B - A, points) with its standard error over placements (frames of one placement
are not independent: the error is mostly a per-placement bias), and a 95 % interval. Frames are
matched by (file, sequence, frame); those outside [0.04, 0.16] m or without an estimate in
either are dropped. Several CSVs per model (comma-separated) are pooled.
usage: depth_paired.py A/per_frame.csv[,A2/per_frame.csv] B/per_frame.csv[,B2/per_frame.csv]"""
import csv, math, statistics, sys

if len(sys.argv) != 3:
    sys.exit(__doc__)


def load(specs):
    d = {}
    for path in specs.split(","):
        try:
            for r in csv.DictReader(open(path)):
                g, p = float(r["gt_tip_m"]), float(r["net_tip_m"])
                if 0.04 <= g <= 0.16 and p == p:
                    d[(r["file"], r["sequence"], int(r["frame"]))] = abs(p - g) / g
        except (OSError, KeyError, ValueError) as e:
            sys.exit(f"{path}: not a readable eval_depth per_frame.csv ({e})")
    return d


a, b = load(sys.argv[1]), load(sys.argv[2])
keys = sorted(set(a) & set(b))
per = {}
for k in keys:
    per.setdefault(k[:2], []).append(100 * (b[k] - a[k]))
if len(per) < 3:
    sys.exit("fewer than 3 placements in common")
means = [statistics.fmean(v) for v in per.values()]
w = [len(v) for v in per.values()]
diff = sum(m * n for m, n in zip(means, w)) / sum(w)  # = the frame-pooled difference
se = statistics.stdev(means) / math.sqrt(len(means))
A = 100 * statistics.fmean(a[k] for k in keys)
B = 100 * statistics.fmean(b[k] for k in keys)
print(f"{len(keys)} frames, {len(per)} placements: A {A:.2f} %, B {B:.2f} %, B - A {diff:+.2f} points "
      f"(SE over placements {se:.2f}, 95 % interval {diff - 1.96 * se:+.2f} .. {diff + 1.96 * se:+.2f}); "
      f"B better in {sum(m < 0 for m in means)} of {len(means)} placements")
