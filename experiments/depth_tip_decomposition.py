#!/usr/bin/python3
"""Where does a RoboDepth model's tip-depth error come from? For every k-th frame of a sequence
file it predicts depth as eval_depth does (area downscale by 2 for 160x128 models on 320x256 files,
bilinear upsampling) and compares, per frame and per placement, the log error of the tip (median
inside the GT tip mask) with the log errors of the instrument's shaft within 12 px of the tip, of
the tissue in a 12 px ring around the tip, and of all tissue. It also prints what an oracle rescale
by the tissue's true scale would score: the best a scale taken from the surroundings (e.g. the
robot's motion, eval_depth --motion-scale-*) could do for the tip. Screening only.
Needs Debian's python3-torch, python3-h5py and python3-numpy (not project dependencies).
usage: depth_tip_decomposition.py SEQS.h5 EVERY MODEL.pt [--save rows.json]"""
import argparse, json, sys, time

import h5py
import numpy as np
import torch
import torch.nn.functional as F

from depth_masks import grow_disc

ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
ap.add_argument("data"), ap.add_argument("every", type=int), ap.add_argument("model")
ap.add_argument("--save", help="write the per-frame read-outs as JSON")
a = ap.parse_args()
torch.set_num_threads(1)
try:
    net = torch.jit.load(a.model).eval()
    f = h5py.File(a.data, "r")["sequences"]
except (OSError, RuntimeError, KeyError) as e:
    sys.exit(f"cannot open the model or the sequences: {e}")


rows, t0 = [], time.time()
for s in f:
    g = f[s]
    for i in range(0, g["images"].shape[0], a.every):
        tip, tool, dep = g["tip_mask"][i] > 0, g["tool_mask"][i] > 0, g["depth"][i]
        d = dep[tip]
        d = d[d > 0]
        if d.size == 0:
            continue
        img = torch.from_numpy(g["images"][i]).permute(2, 0, 1)[None].float() / 255.0
        with torch.inference_mode():
            p = net(F.avg_pool2d(img, 2))
            up = F.interpolate(p, size=tip.shape, mode="bilinear", align_corners=False)[0, 0].numpy()
        valid, near = dep > 0, grow_disc(tip, 12)
        ring, shaft, tissue = near & ~tool & valid, near & tool & ~tip & valid, valid & ~tool
        med = lambda x, m: float(np.median(x[m])) if m.sum() > 3 else float("nan")
        rows.append(dict(seq=s, frame=i, gt=float(np.median(d)), tip=float(np.median(up[tip])),
                         ring_gt=med(dep, ring), ring=med(up, ring), shaft_gt=med(dep, shaft),
                         shaft=med(up, shaft), scene=float(np.median(up[tissue] / dep[tissue]))))
    print(f"{s}: {len(rows)} frames, {time.time() - t0:.0f} s", file=sys.stderr, flush=True)
if a.save:
    json.dump(rows, open(a.save, "w"))
rows = [r for r in rows if 0.04 <= r["gt"] <= 0.16]
if not rows:
    sys.exit("no frame with a tip depth in [0.04, 0.16] m")
A = lambda k: np.array([r[k] for r in rows], float)
gt, tip, S = A("gt"), A("tip"), np.array([r["seq"] for r in rows])
seqs = sorted(set(S))
pm = lambda v: np.array([np.nanmean(v[S == s]) for s in seqs])
absrel = lambda p: 100 * np.nanmean(np.abs(p - gt) / gt)
e_tip = np.log(tip / gt)
print(f"{len(rows)} frames, {len(seqs)} placements; tip AbsRel {absrel(tip):.2f} %, log error "
      f"mean {e_tip.mean():+.3f}, SD {e_tip.std():.3f}, SD of the placement means {pm(e_tip).std():.3f}")
parts = {"shaft next to the tip": np.log(A("shaft") / A("shaft_gt")),
         "tissue ring around the tip": np.log(A("ring") / A("ring_gt")),
         "all tissue (median pred/GT)": np.log(A("scene"))}
for n, v in parts.items():
    ok = np.isfinite(v)
    print(f"{n:28s} log error mean {np.nanmean(v):+.3f}; r with the tip's: frame "
          f"{np.corrcoef(e_tip[ok], v[ok])[0, 1]:+.2f}, placement {np.corrcoef(pm(e_tip), pm(v))[0, 1]:+.2f}")
rel = e_tip - parts["tissue ring around the tip"]
print(f"tip relative to its ring: log error mean {np.nanmean(rel):+.3f}, SD of the placement "
      f"means {np.nanstd(pm(rel)):.3f}")
ring_s = A("ring") / A("ring_gt")
pr = {s: np.exp(np.nanmedian(np.log(ring_s[S == s]))) for s in seqs}
own = {s: np.exp(np.median(e_tip[S == s])) for s in seqs}
print(f"oracle rescale of the tip by the ring's true scale: per frame {absrel(tip / ring_s):.2f} %, "
      f"per placement {absrel(tip / np.array([pr[s] for s in S])):.2f} %; by all tissue's per frame "
      f"{absrel(tip / A('scene')):.2f} %; by the tip's own per-placement median "
      f"{absrel(tip / np.array([own[s] for s in S])):.2f} %")
