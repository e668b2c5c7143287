#!/usr/bin/env python3
"""Same segmenter weights under PyTorch eager (bench/eager_models.py) and under torch.jit.load in
Python; prints ms per forward (1x3xHxW at the card's size, one thread) and checks that eager and
TorchScript agree. Used by bench/bench_seg.sh."""
import json
import os
import sys
import time

import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import eager_models as em  # noqa: E402

torch.set_num_threads(1)
p, card, ts = em.load(sys.argv[1])
H, W = card["input_height"], card["input_width"]
unet11 = em.unet11(p, card)


def time_ms(f, x, seconds=3.0):
    for _ in range(3):
        f(x)
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        f(x)
        n += 1
    return 1000.0 * (time.perf_counter() - t0) / n


with torch.inference_mode():
    x = torch.rand(1, 3, H, W)
    diff = (unet11(x) - ts(x)).abs().max().item()
    print(json.dumps({"eager_ms": time_ms(unet11, x), "torchscript_py_ms": time_ms(ts, x),
                      "max_abs_diff_eager_vs_torchscript": diff}))
