#!/usr/bin/env python3
"""Is the per-placement scale bias model noise or a property of the placement? For each eval_depth
per_frame.csv (same held-out file), the median pred/GT tip depth per placement; then the correlation
of those medians between models, each model's between-placement SD, the SD of the models' mean and
their mean disagreement. With --data SEQS.h5 (the evaluated file) also the correlation of the first
model's medians with the placement's mean brightness (inside the image circle), median scene depth,
mean tip depth and their ratio. Needs numpy (and h5py for --data): /usr/bin/python3 on Debian.
  experiments/depth_placement_bias.py A/per_frame.csv B/per_frame.csv X2/per_frame.csv:2 [--data test48.h5]
A ":F" suffix divides that model's depths by F (the x2-translation model: ":2")."""
import argparse, csv, statistics, sys

import numpy as np

ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
ap.add_argument("csv", nargs="+", help="per_frame.csv[:divisor]")
ap.add_argument("--data", help="the evaluated sequence file, for the placement correlates")
a = ap.parse_args()


def medians(spec):
    path, _, div = spec.partition(":")
    per = {}
    try:
        rows = list(csv.DictReader(open(path)))
    except OSError as e:
        sys.exit(f"{path}: {e.strerror}")
    for r in rows:
        try:
            g, p = float(r["gt_tip_m"]), float(r["net_tip_m"]) / float(div or 1.0)
        except (KeyError, ValueError):
            sys.exit(f"{path}: not an eval_depth per_frame.csv with gt_tip_m and net_tip_m")
        if 0.04 <= g <= 0.16 and p == p:
            per.setdefault(r["sequence"], []).append((int(r["frame"]), p / g, g))
    return {s: v for s, v in per.items()}


models = [medians(c) for c in a.csv]
keys = sorted(set.intersection(*(set(m) for m in models)))
if len(keys) < 3:
    sys.exit("fewer than 3 placements in common")
M = np.array([[statistics.median(r for _, r, _ in m[s]) for s in keys] for m in models])
print(f"{len(keys)} placements, {len(models)} models: {', '.join(a.csv)}")
if len(models) > 1:
    print("correlation of the per-placement median pred/GT between models:")
    print(np.array2string(np.corrcoef(M), precision=2))
print("between-placement SD per model:", np.array2string(M.std(1), precision=3))
if len(models) > 1:
    print(f"SD of the models' mean over placements {M.mean(0).std():.3f}; "
          f"mean disagreement between models (SD per placement) {M.std(0).mean():.3f}")
if a.data:
    import h5py

    try:
        f = h5py.File(a.data, "r")
    except OSError as e:
        sys.exit(f"{a.data}: cannot open as HDF5 ({e})")
    missing = [s for s in keys if s not in f.get("sequences", {})]
    if missing:
        sys.exit(f"{a.data}: no /sequences/{missing[0]} (is it the file the CSVs were scored on?)")
    with f:
        feats = {"brightness": [], "median scene depth": [], "mean tip depth": [], "scene/tip": []}
        for s in keys:
            g = f["sequences"][s]
            fr = sorted(i for i, _, _ in models[0][s])
            img = np.stack([g["images"][i] for i in fr]).astype(np.float32) / 255.0
            dep = np.stack([g["depth"][i] for i in fr])
            scene = float(np.median(dep[dep > 0]))
            tip = statistics.mean(gt for _, _, gt in models[0][s])  # eval_depth's GT tip depth
            feats["brightness"].append(float(img[img.sum(-1) > 0.02].mean()))
            feats["median scene depth"].append(scene)
            feats["mean tip depth"].append(tip)
            feats["scene/tip"].append(scene / tip)
    for n, v in feats.items():
        print(f"correlation of model 1's median pred/GT with {n}: {np.corrcoef(M[0], v)[0, 1]:+.2f}")
