#!/usr/bin/env python3
"""Pool eval_depth per_frame.csv files (e.g. the 6-placement test file and the 12 further
placements) into one tip-depth AbsRel table: per bin and overall over frames, and the spread over
placements (per-sequence mean AbsRel and median pred/GT ratio). Frames without an estimate (nan)
are counted as missing, as eval_depth does.
usage: depth_pool.py [--column net_tip_m|cyl_tip_m|net_ms_tip_m] A/per_frame.csv [B/per_frame.csv ...]"""
import csv, statistics, sys

args = sys.argv[1:]
col = "net_tip_m"
if args[:1] == ["--column"]:
    col, args = args[1], args[2:]
if not args:
    sys.exit(__doc__)
bins = [(0.04, 0.08), (0.08, 0.12), (0.12, 0.16)]
rel, by_bin, by_seq, missing, outside = [], [[] for _ in bins], {}, 0, 0
for path in args:
    for r in csv.DictReader(open(path)):
        g, p = float(r["gt_tip_m"]), float(r[col])
        if p != p:
            missing += 1
            continue
        e = abs(p - g) / g
        k = next((k for k, (lo, hi) in enumerate(bins)
                  if lo <= g < hi or (k == len(bins) - 1 and g == hi)), None)
        if k is None:  # outside [0.04, 0.16] m: not in eval_depth's overall either
            outside += 1
            continue
        by_bin[k].append(e)
        rel.append(e)
        by_seq.setdefault((r["file"], r["sequence"]), []).append((e, p / g))
if not rel:
    sys.exit(f"no frames with a {col} estimate")
pct = lambda v: f"{100 * statistics.mean(v):.2f} ± {100 * statistics.pstdev(v):.2f} % ({len(v)})" if v else "empty"
print(f"{col}: {len(args)} file(s), {len(by_seq)} placements, {len(rel)} frames, {missing} without an estimate, {outside} outside the bins")
for (lo, hi), v in zip(bins, by_bin):
    print(f"  [{lo:.2f}, {hi:.2f}) m: {pct(v)}")
print(f"  overall: {pct(rel)}")
seq_rel = [statistics.mean(e for e, _ in v) for v in by_seq.values()]
seq_ratio = [statistics.median(q for _, q in v) for v in by_seq.values()]
print(f"  per placement: AbsRel {100 * min(seq_rel):.1f}-{100 * max(seq_rel):.1f} % "
      f"(median {100 * statistics.median(seq_rel):.1f} %), median pred/GT {min(seq_ratio):.3f}-{max(seq_ratio):.3f}")
