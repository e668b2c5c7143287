#!/usr/bin/python3
"""Would one log-affine recalibration of RoboDepth's output help? Fits log GT = a + b log pred on
the tip depths of one eval_depth per_frame.csv (a validation set) and applies it to another (a
test set): prints the slope and offset, and the tip AbsRel of both sets before and after.
A slope above 1 would mean the model compresses depths towards the middle.
usage: depth_recalibration.py FIT/per_frame.csv APPLY/per_frame.csv"""
import csv, sys

import numpy as np

if len(sys.argv) != 3:
    sys.exit(__doc__)


def load(path):
    g, p = [], []
    try:
        for r in csv.DictReader(open(path)):
            G, P = float(r["gt_tip_m"]), float(r["net_tip_m"])
            if 0.04 <= G <= 0.16 and P == P and P > 0:
                g.append(G), p.append(P)
    except (OSError, KeyError, ValueError) as e:
        sys.exit(f"{path}: not a readable eval_depth per_frame.csv ({e})")
    if len(g) < 10:
        sys.exit(f"{path}: fewer than 10 frames with an estimate")
    return np.log(g), np.log(p)


absrel = lambda g, p: 100 * np.mean(np.abs(np.exp(p) - np.exp(g)) / np.exp(g))
gf, pf = load(sys.argv[1])
ga, pa = load(sys.argv[2])
b, a = np.polyfit(pf, gf, 1)
print(f"fit on {sys.argv[1]} ({len(gf)} frames): log GT = {a:+.3f} + {b:.3f} log pred")
print(f"  fit set:   {absrel(gf, pf):.2f} % -> {absrel(gf, a + b * pf):.2f} %")
print(f"  apply set: {absrel(ga, pa):.2f} % -> {absrel(ga, a + b * pa):.2f} % ({len(ga)} frames)")
