#!/usr/bin/env python3
"""This machine's float32 GEMM peak (torch.mm, 2048x2048, Debian's python3-torch: the same LibTorch
the trainers link, whose matrix products go to OpenBLAS) on 1 and 2 cores, and the multiply-add work of one training image of each
CPU-profile trainer: the forward convolutions of the shipped networks (bench/eager_models.py, the
same architecture and widths as configs/seg_cpu.yaml and configs/robodepth_cpu.yaml) at the
training input size, times 3 for forward + backward (input and weight gradients). Losses,
warping, augmentation and the optimizer are left out, so a share of the peak computed from it is
a lower bound. Prints JSON. Used for docs/RESULTS.md §15.
  bench/train_flops.py"""
import json
import os
import subprocess
import sys

import torch
import torch.nn.functional as F

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import eager_models as em  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def gemm_gflops(threads, n=2048, seconds=3.0):
    """torch.mm GFLOP/s with `threads` cores: run in a child process, since torch.mm goes to
    OpenBLAS, whose thread count is fixed by OPENBLAS_NUM_THREADS when it loads."""
    code = f"""
import time, torch
torch.set_num_threads({threads})
a, b = torch.rand({n}, {n}), torch.rand({n}, {n})
a @ b; a @ b
k, t0 = 0, time.perf_counter()
while time.perf_counter() - t0 < {seconds}:
    a @ b
    k += 1
print(2.0 * {n} ** 3 * k / (time.perf_counter() - t0) / 1e9)
"""
    env = dict(os.environ, OPENBLAS_NUM_THREADS=str(threads), OMP_NUM_THREADS=str(threads))
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True)
    return float(out.stdout.strip().splitlines()[-1])


def forward_flops(net, h, w):
    total = [0]
    conv, convt = F.conv2d, F.conv_transpose2d

    def count(x, wt, b=None, stride=1, padding=0, *args, **kw):
        y = conv(x, wt, b, stride, padding, *args, **kw)
        total[0] += 2 * y.numel() * wt.shape[1] * wt.shape[2] * wt.shape[3]
        return y

    def count_t(x, wt, b=None, stride=1, padding=0, output_padding=0, *args, **kw):
        y = convt(x, wt, b, stride, padding, output_padding, *args, **kw)
        total[0] += 2 * x.numel() * wt.shape[1] * wt.shape[2] * wt.shape[3]
        return y

    F.conv2d, F.conv_transpose2d = count, count_t
    try:
        with torch.inference_mode():
            net(torch.rand(1, 3, h, w))
    finally:
        F.conv2d, F.conv_transpose2d = conv, convt
    return total[0]


p, card, _ = em.load(os.path.join(ROOT, "weights/seg_phantom.pt"))  # width 1/8, as seg_cpu.yaml
seg = 3 * forward_flops(em.unet11(p, card), 128, 160)                # its 128x160 crops
p, card, _ = em.load(os.path.join(ROOT, "weights/robodepth_phantom.pt"))  # width 1/4, 160x128
depth = 3 * forward_flops(em.robodepth(p, card), card["input_height"], card["input_width"])
print(json.dumps({"gemm_gflops": {"1_thread": gemm_gflops(1), "2_threads": gemm_gflops(2)},
                  "train_gflop_per_image": {"train_seg": seg / 1e9, "train_robodepth": depth / 1e9}}))
