#!/usr/bin/python3
"""Where Eq. (4)'s minimum lies when the ground-truth depth is scaled by s, on the instrument and
on the tissue, per placement: with and without compensating the scope light's inverse-square
falloff in the warped source (brightness x (|P_src| / |P_tgt|)^e, e = 2 / gamma).

A training signal that is right on the instrument has its minimum at s = 1. The light rides on the
scope, so irradiance goes as 1/r^2: at 5 cm, 1 mm of travel along the view axis changes r by 2 %
and the irradiance by 4 %, a change Eq. (4) can only absorb by moving the depth. This measures how far, before any training. Needs python3-torch, -h5py, -numpy.
--downscale 2 works at train_robodepth's CPU-profile resolution (160x128 from 320x256): images,
masks and depth area-averaged, K rescaled as the trainer does.
usage: depth_loss_optimum.py SEQS.h5 [--sequences 24] [--strides 1,2,4,8,16] [--exponent 0.909]
                             [--downscale 1]"""
import argparse, sys

import h5py
import numpy as np
import torch
import torch.nn.functional as F

ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
ap.add_argument("data")
ap.add_argument("--sequences", type=int, default=24, help="first N sequences of the file")
ap.add_argument("--strides", default="1,2,4,8,16", help="frame gaps n - m of the pairs")
ap.add_argument("--exponent", type=float, default=2 / 2.2, help="falloff exponent in pixel values")
ap.add_argument("--alpha", type=float, default=0.85)
ap.add_argument("--downscale", type=int, default=1, help="area-downscale factor (2 = CPU profile)")
a = ap.parse_args()
torch.set_num_threads(1)
scales = torch.linspace(0.7, 1.3, 31)


def ssim_err(x, y):
    """monodepth2's 3x3 SSIM dissimilarity (1 - SSIM) / 2 per pixel, mean over channels."""
    x, y = F.pad(x, (1, 1, 1, 1), mode="reflect"), F.pad(y, (1, 1, 1, 1), mode="reflect")
    mx, my = F.avg_pool2d(x, 3, 1), F.avg_pool2d(y, 3, 1)
    sx = F.avg_pool2d(x * x, 3, 1) - mx * mx
    sy = F.avg_pool2d(y * y, 3, 1) - my * my
    sxy = F.avg_pool2d(x * y, 3, 1) - mx * my
    c1, c2 = 0.01**2, 0.03**2
    s = ((2 * mx * my + c1) * (2 * sxy + c2)) / ((mx * mx + my * my + c1) * (sx + sy + c2))
    return ((1 - s) / 2).clamp(0, 1).mean(1, keepdim=True)


def warp(src, depth, K, T):
    """src [1,3,H,W], depth [1,1,H,W] of the target, T = T_src_tgt: the warped source, validity,
    and the ratio |P_src| / |P_tgt| of each target pixel's point."""
    H, W = depth.shape[-2:]
    v, u = torch.meshgrid(torch.arange(H, dtype=torch.float64), torch.arange(W, dtype=torch.float64), indexing="ij")
    rays = torch.linalg.solve(K, torch.stack([u, v, torch.ones_like(u)]).reshape(3, -1))
    P = rays * depth.reshape(1, -1).double()
    Q = T[:3, :3] @ P + T[:3, 3:4]
    z = Q[2].clamp_min(1e-6)
    uv = (K @ (Q / z))[:2]
    gx, gy = (uv[0] + 0.5) / W * 2 - 1, (uv[1] + 0.5) / H * 2 - 1
    grid = torch.stack([gx, gy], -1).reshape(1, H, W, 2).float()
    out = F.grid_sample(src, grid, mode="bilinear", padding_mode="border", align_corners=False)
    ok = (Q[2] > 1e-4) & (gx.abs() < 1) & (gy.abs() < 1)
    ratio = (Q.norm(dim=0) / P.norm(dim=0).clamp_min(1e-9)).reshape(1, 1, H, W).float()
    return out, ok.reshape(1, 1, H, W).float(), ratio


try:
    seqs = h5py.File(a.data, "r")["sequences"]
except (OSError, KeyError) as e:
    sys.exit(f"{a.data}: not a sequence file ({e})")
names = sorted(seqs)[: a.sequences]
strides = [int(s) for s in a.strides.split(",")]
rows = []  # per sequence: argmin s on tool / tissue, plain / compensated
for name in names:
    g = seqs[name]
    if "tool_mask" not in g or "depth" not in g:
        sys.exit(f"{a.data}: /sequences/{name} lacks depth or tool_mask")
    K = torch.from_numpy(g["K"][:]).clone()
    f_ = a.downscale
    if f_ > 1:  # u' = (u + 0.5) / f - 0.5, as scale_intrinsics
        K[:2, :] /= f_
        K[0, 2] += 0.5 / f_ - 0.5
        K[1, 2] += 0.5 / f_ - 0.5
    down = (lambda t: F.avg_pool2d(t, f_)) if f_ > 1 else (lambda t: t)
    Tc = [torch.from_numpy(t @ g["T_ee_cam"][:]) for t in g["T_base_ee"][:]]
    N = len(Tc)
    img = lambda i: down(torch.from_numpy(g["images"][i]).permute(2, 0, 1)[None].float() / 255)
    curves = {k: torch.zeros(len(scales)) for k in ("tool", "tool_c", "tissue", "tissue_c")}
    for st in strides:
        for m in range(0, N - st, max(st, 4)):
            n = m + st
            for t, s_ in ((m, n), (n, m)):  # both directions, as in training
                It, Is = img(t), img(s_)
                D = down(torch.from_numpy(g["depth"][t])[None, None])
                tool = (down(torch.from_numpy(g["tool_mask"][t] > 0)[None, None].float()) > 0).float()
                r_ = max(1, 2 // f_)  # the silhouette's both sides: 2 px at full size
                tool = F.max_pool2d(tool, 2 * r_ + 1, 1, r_)
                lit = (Is.sum(1, keepdim=True) > 6 / 255).float()
                T = torch.linalg.inv(Tc[s_]) @ Tc[t]
                for i, sc in enumerate(scales):
                    w, ok, ratio = warp(torch.cat([Is, lit], 1), D * sc, K, T)
                    valid = ok * (w[:, 3:] > 0.999).float() * (D > 0).float() * (It.sum(1, keepdim=True) > 6 / 255).float()
                    for comp in (False, True):
                        rec = w[:, :3] * ratio.pow(a.exponent) if comp else w[:, :3]
                        e = a.alpha * ssim_err(It, rec) + (1 - a.alpha) * (It - rec).abs().mean(1, keepdim=True)
                        sfx = "_c" if comp else ""
                        for region, msk in (("tool", tool), ("tissue", 1 - tool)):
                            wgt = valid * msk
                            curves[region + sfx][i] += float((e * wgt).sum() / wgt.sum().clamp_min(1))
    best = {k: float(scales[int(torch.argmin(c))]) for k, c in curves.items()}
    rows.append(best)
    print(f"{name}: argmin s  tool {best['tool']:.2f} -> {best['tool_c']:.2f}   "
          f"tissue {best['tissue']:.2f} -> {best['tissue_c']:.2f}", flush=True)

for k, label in (("tool", "instrument, plain"), ("tool_c", "instrument, compensated"),
                 ("tissue", "tissue, plain"), ("tissue_c", "tissue, compensated")):
    v = np.array([r[k] for r in rows])
    print(f"{label:26s} argmin s: median {np.median(v):.3f}  mean {v.mean():.3f}  SD {v.std():.3f}  "
          f"mean |log s| {np.abs(np.log(v)).mean():.3f}  ({len(v)} sequences)")
