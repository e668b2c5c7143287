#!/usr/bin/python3
"""What does RoboDepth's tip error track? For every frame of eval_depth per_frame.csv files (the
same evaluated file; several models are averaged in log space), the log error log(pred / GT) of
the tip depth against geometric features of the frame's ground truth: GT tip depth, tip-mask area
(px) and area x depth^2 (the tip's physical size and aspect), tool-mask area, the tip's distance
from the image centre (normalised by fx), the shaft's angle to the optical axis (3-D principal
axis of the shaft's GT points), the share of tip pixels that survive a 1-px erosion (thin jaws),
the tip's depth spread (P90 - P10 over the mask, / GT), the median depth of the tissue ring around
the tip over the tip's depth, and the tip's mean brightness. Prints per-frame, per-placement
(placement means) and within-placement (demeaned) correlations. Needs numpy and h5py.
usage: depth_tip_features.py SEQS.h5 A/per_frame.csv [B/per_frame.csv ...] [--json OUT]"""
import argparse, csv, json, sys

import h5py
import numpy as np

from depth_masks import grow_disc

ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
ap.add_argument("data"), ap.add_argument("csv", nargs="+")
ap.add_argument("--json", help="write the per-frame rows here")
a = ap.parse_args()


def load(path):
    d = {}
    try:
        for r in csv.DictReader(open(path)):
            g, p = float(r["gt_tip_m"]), float(r["net_tip_m"])
            if 0.04 <= g <= 0.16 and p == p:
                d[(r["sequence"], int(r["frame"]))] = np.log(p / g)
    except (OSError, KeyError, ValueError) as e:
        sys.exit(f"{path}: not a readable eval_depth per_frame.csv ({e})")
    return d


models = [load(c) for c in a.csv]
keys = sorted(set.intersection(*(set(m) for m in models)))
try:
    seqs = h5py.File(a.data, "r")["sequences"]
except (OSError, KeyError) as e:
    sys.exit(f"{a.data}: not a sequence file ({e})")
rows = []
for s, i in keys:
    g = seqs[s]
    K = g["K"][()]
    tip, tool, dep = g["tip_mask"][i] > 0, g["tool_mask"][i] > 0, g["depth"][i]
    if not tip.any():
        continue
    gt = float(np.median(dep[tip]))
    ring = grow_disc(tip, 10) & ~tool & (dep > 0)
    ys, xs = np.nonzero(tip)
    sy, sx = np.nonzero(tool & ~tip)
    z = dep[sy, sx]
    P = np.stack([(sx - K[0, 2]) / K[0, 0] * z, (sy - K[1, 2]) / K[1, 1] * z, z], 1)
    ang = np.nan
    if len(P) > 20:
        _, _, vt = np.linalg.svd(P - P.mean(0), full_matrices=False)
        ang = float(np.degrees(np.arccos(abs(vt[0, 2]))))
    rows.append(dict(
        seq=s, frame=i, e=float(np.mean([m[(s, i)] for m in models])), gt=gt,
        tip_area=float(tip.sum()), tip_size=float(tip.sum() * gt * gt * 1e4),
        tool_area=float(tool.sum()),
        off_centre=float(np.hypot(xs.mean() - K[0, 2], ys.mean() - K[1, 2]) / K[0, 0]),
        shaft_angle=ang, thin=float((~grow_disc(~tip, 1)).sum() / tip.sum()),
        spread=float((np.percentile(dep[tip], 90) - np.percentile(dep[tip], 10)) / gt),
        ring_over_tip=float(np.median(dep[ring]) / gt) if ring.any() else np.nan,
        brightness=float(g["images"][i][tip].mean())))
if len(rows) < 10:
    sys.exit("fewer than 10 frames in common")
if a.json:
    json.dump(rows, open(a.json, "w"))
names = sorted({r["seq"] for r in rows})
E = np.array([r["e"] for r in rows])
idx = np.array([names.index(r["seq"]) for r in rows])
pe = np.array([E[idx == k].mean() for k in range(len(names))])
print(f"{len(rows)} frames, {len(names)} placements, {len(models)} model(s); log error SD "
      f"{E.std():.3f} per frame, {pe.std():.3f} between placements")
print(f"{'feature':14s} {'frame r':>8s} {'placement r':>12s} {'within r':>9s}")
for k in [k for k in rows[0] if k not in ("seq", "frame", "e")]:
    v = np.array([r[k] for r in rows], float)
    ok = np.isfinite(v)
    pv = np.array([np.nanmean(v[idx == j]) if ok[idx == j].any() else np.nan for j in range(len(names))])
    okp = np.isfinite(pv)
    de, dv = E - pe[idx], v - pv[idx]
    c = lambda x, y: np.corrcoef(x, y)[0, 1]
    print(f"{k:14s} {c(E[ok], v[ok]):+8.2f} {c(pe[okp], pv[okp]):+12.2f} {c(de[ok], dv[ok]):+9.2f}")
