#!/usr/bin/env python3
"""Pool eval_depth per_frame.csv files (e.g. the 6-placement test file and the 12 further
placements) into one tip-depth AbsRel table: per bin and overall over frames, and the spread over
placements (per-sequence mean AbsRel and median pred/GT ratio), and how much of the error is a
per-placement scale: the spread of the per-placement median ratio, the mean spread of the ratio
inside a placement, and the AbsRel left if each placement were divided by its own median ratio
(an oracle, not a method). Frames without an estimate (nan)
are counted as missing, and frames outside the bins apart, as eval_depth does.

--ensemble treats the CSVs as different models scored on the same frames (same file, sequence,
frame rows) and pools the geometric mean of their estimates per frame. It is a screening tool:
a shipped ensemble must be exported and scored by eval_depth like any model.
usage: depth_pool.py [--column net_tip_m|cyl_tip_m|net_ms_tip_m] [--bins 0.04,0.08,0.12,0.16]
                     [--ensemble] A/per_frame.csv [B/per_frame.csv ...]"""
import csv, math, statistics, sys

args = sys.argv[1:]
col, edges, ensemble = "net_tip_m", [0.04, 0.08, 0.12, 0.16], False
while args[:1] and args[0].startswith("--"):
    if args[0] == "--column" and len(args) > 1:
        col, args = args[1], args[2:]
    elif args[0] == "--bins" and len(args) > 1:
        edges, args = [float(x) for x in args[1].split(",")], args[2:]
    elif args[0] == "--ensemble":
        ensemble, args = True, args[1:]
    else:
        sys.exit(__doc__)
if not args or len(edges) < 2 or any(b <= a for a, b in zip(edges, edges[1:])):
    sys.exit(__doc__)
bins = list(zip(edges, edges[1:]))

# rows: (file, sequence, frame) -> (gt, prediction); an ensemble takes the geometric mean.
rows = {}
for path in args:
    seen = {}
    try:
        for r in csv.DictReader(open(path)):
            seen[(r["file"], r["sequence"], r["frame"])] = (float(r["gt_tip_m"]), float(r[col]))
    except OSError as e:
        sys.exit(f"depth_pool.py: cannot read {path}: {e.strerror}")
    except (KeyError, ValueError) as e:
        sys.exit(f"depth_pool.py: {path} is not an eval_depth per_frame.csv with column {col} ({e})")
    if not ensemble:
        rows.update(seen)
    elif not rows:
        rows = {k: (g, [p]) for k, (g, p) in seen.items()}
    else:
        if seen.keys() != rows.keys():
            sys.exit(f"--ensemble: {path} does not score the same frames as {args[0]}")
        for k, (g, p) in seen.items():
            rows[k][1].append(p)
if ensemble:
    rows = {k: (g, math.exp(statistics.mean(math.log(p) for p in ps)) if all(p == p and p > 0 for p in ps) else float("nan"))
            for k, (g, ps) in rows.items()}

rel, by_bin, by_seq, missing, outside = [], [[] for _ in bins], {}, 0, 0
for (f, seq, _), (g, p) in rows.items():
    if p != p:
        missing += 1
        continue
    e = abs(p - g) / g
    k = next((k for k, (lo, hi) in enumerate(bins)
              if lo <= g < hi or (k == len(bins) - 1 and g == hi)), None)
    if k is None:  # outside the bins: not in eval_depth's overall either
        outside += 1
        continue
    by_bin[k].append(e)
    rel.append(e)
    by_seq.setdefault((f, seq), []).append((e, p / g))
if not rel:
    sys.exit(f"no frames with a {col} estimate")
pct = lambda v: f"{100 * statistics.mean(v):.2f} ± {100 * statistics.pstdev(v):.2f} % ({len(v)})" if v else "empty"
what = f"ensemble of {len(args)} models" if ensemble else f"{len(args)} file(s)"
print(f"{col}: {what}, {len(by_seq)} placements, {len(rel)} frames, {missing} without an estimate, {outside} outside the bins")
for (lo, hi), v in zip(bins, by_bin):
    print(f"  [{lo:.2f}, {hi:.2f}) m: {pct(v)}")
seq_rel = [statistics.mean(e for e, _ in v) for v in by_seq.values()]
# The frames of a placement share its bias, so the overall mean's uncertainty is over placements:
# SE of the frame-weighted mean from the spread of the placements' means (0 with one placement).
n_seq = [len(v) for v in by_seq.values()]
W = sum(n_seq)
se = (math.sqrt(sum((n / W) ** 2 * (m - statistics.mean(rel)) ** 2 for m, n in zip(seq_rel, n_seq))
                * len(n_seq) / max(1, len(n_seq) - 1)) if len(n_seq) > 1 else 0.0)
print(f"  overall: {pct(rel)}; SE over placements {100 * se:.2f} points "
      f"(95 % interval {100 * (statistics.mean(rel) - 1.96 * se):.2f}-{100 * (statistics.mean(rel) + 1.96 * se):.2f} %)")
seq_ratio = [statistics.median(q for _, q in v) for v in by_seq.values()]
print(f"  per placement: AbsRel {100 * min(seq_rel):.1f}-{100 * max(seq_rel):.1f} % "
      f"(median {100 * statistics.median(seq_rel):.1f} %), median pred/GT {min(seq_ratio):.3f}-{max(seq_ratio):.3f}")
within = statistics.mean(statistics.pstdev([q for _, q in v]) for v in by_seq.values())
oracle = [abs(q / statistics.median(r for _, r in v) - 1.0) for v in by_seq.values() for _, q in v]
print(f"  scale: between-placement SD of the median ratio {statistics.pstdev(seq_ratio):.3f}, "
      f"mean within-placement SD {within:.3f}; per-placement rescaled (oracle) AbsRel "
      f"{100 * statistics.mean(oracle):.2f} %")
