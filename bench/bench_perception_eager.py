#!/usr/bin/env python3
"""deploy's perception step as a research script runs it: the same weights in PyTorch eager
(bench/eager_models.py), the same frames (raw RGB written by bench_perception --dump). Per frame:
segmenter -> mask (argmax) -> tip point (mask centroid: simpler than deploy's tracker) -> depth
network on the frame resized to its input -> depth map back at the frame's size -> median inside
the mask. Prints p50/p95 [ms] for the segmenter, the depth network and the step as JSON.
  bench_perception_eager.py SEG.pt DEPTH.pt FRAMES.rgb WIDTH HEIGHT THREADS [REPEAT]"""
import json
import os
import statistics
import sys
import time

import torch
import torch.nn.functional as F

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import eager_models as em  # noqa: E402

seg_path, depth_path, frames_path = sys.argv[1:4]
W, H, threads = int(sys.argv[4]), int(sys.argv[5]), int(sys.argv[6])
repeat = int(sys.argv[7]) if len(sys.argv) > 7 else 3
torch.set_num_threads(threads)
raw = torch.frombuffer(bytearray(open(frames_path, "rb").read()), dtype=torch.uint8)
frames = raw.view(-1, H, W, 3)
ps, cs, ts_seg = em.load(seg_path)
pd, cd, ts_depth = em.load(depth_path)
seg, depth = em.unet11(ps, cs), em.robodepth(pd, cd)


def to_input(rgb, h, w):  # HxWx3 uint8 -> 1x3xhxw float [0,1], area resize as deploy's
    x = rgb.permute(2, 0, 1).unsqueeze(0).float() / 255.0
    return x if (h, w) == (H, W) else F.interpolate(x, size=(h, w), mode="area")


def seg_mask(rgb):
    logits = seg(to_input(rgb, cs["input_height"], cs["input_width"]))
    if logits.shape[-2:] != (H, W):
        logits = F.interpolate(logits, size=(H, W), mode="bilinear", align_corners=False)
    return torch.softmax(logits, 1)[0].argmax(0) == 1


def depth_map(rgb):
    d = depth(to_input(rgb, cd["input_height"], cd["input_width"]))
    return F.interpolate(d, size=(H, W), mode="bilinear", align_corners=False)[0, 0]


def step(rgb):
    mask = seg_mask(rgb)
    if not bool(mask.any()):
        return None
    ys, xs = torch.nonzero(mask, as_tuple=True)
    tip = (xs.float().mean().item(), ys.float().mean().item())
    return tip, depth_map(rgb)[mask].median().item()


with torch.inference_mode():
    x = torch.rand(1, 3, cs["input_height"], cs["input_width"])
    diff_seg = (seg(x) - ts_seg(x)).abs().max().item()
    x = torch.rand(1, 3, cd["input_height"], cd["input_width"])
    diff_depth = (depth(x) - ts_depth(x)).abs().max().item()
    variants = {"segmenter": seg_mask, "depth": depth_map, "step": step}
    ms = {k: [] for k in variants}
    for f in frames:  # warm-up
        for fn in variants.values():
            fn(f)
    found = 0
    for _ in range(repeat):
        for f in frames:
            for k, fn in variants.items():
                t0 = time.perf_counter()
                r = fn(f)
                ms[k].append(1e3 * (time.perf_counter() - t0))
                found += k == "step" and r is not None


def pct(v, p):  # linear interpolation between order statistics, as numpy's default
    return statistics.quantiles(v, n=100, method="inclusive")[round(100 * p) - 1]


print(json.dumps({"threads": threads, "tips_found": found,
                  "max_abs_diff_eager_vs_torchscript": {"segmenter": diff_seg, "depth": diff_depth},
                  "variants": {k: {"p50_ms": pct(v, 0.5), "p95_ms": pct(v, 0.95)}
                               for k, v in ms.items()}}))
