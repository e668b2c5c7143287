#!/usr/bin/python3
"""Share of the network-resolution pixels inside the scope's image circle that the instrument
covers in a sequence file, as train_robodepth --tool-weight sees it (2x area downscale, any
overlap counts), plain and grown by --dilate px. Needs python3-torch, python3-h5py, python3-numpy.
usage: depth_tool_share.py SEQS.h5 [--every 5] [--dilate 2]"""
import argparse, sys

import h5py
import numpy as np
import torch
import torch.nn.functional as F

ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
ap.add_argument("data"), ap.add_argument("--every", type=int, default=5)
ap.add_argument("--dilate", type=int, default=2)
a = ap.parse_args()
try:
    seqs = h5py.File(a.data, "r")["sequences"]
except (OSError, KeyError) as e:
    sys.exit(f"{a.data}: not a sequence file ({e})")
plain, grown = [], []
for s in seqs:
    g = seqs[s]
    if "tool_mask" not in g:
        sys.exit(f"{a.data}: /sequences/{s} has no tool_mask")
    for i in range(0, g["tool_mask"].shape[0], a.every):
        m = F.avg_pool2d(torch.from_numpy((g["tool_mask"][i] > 0).astype(np.float32))[None, None], 2) > 0
        grey = torch.from_numpy(g["images"][i]).float().sum(-1)[None, None]
        inside = F.avg_pool2d(grey, 2) > 6  # not the black field stop
        d = F.max_pool2d(m.float(), 2 * a.dilate + 1, 1, a.dilate) > 0
        n = inside.sum().item()
        plain.append((m & inside).sum().item() / n)
        grown.append((d & inside).sum().item() / n)
print(f"{len(plain)} frames: the instrument covers {100 * np.mean(plain):.1f} % of the in-circle "
      f"pixels (median {100 * np.median(plain):.1f} %), {100 * np.mean(grown):.1f} % grown by "
      f"{a.dilate} px")
