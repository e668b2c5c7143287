#!/usr/bin/env python3
"""Same segmenter weights under PyTorch eager (functional UNet11 written here in Python) and
under torch.jit.load in Python; prints ms per forward (1x3x256x320, one thread) and checks that
eager and TorchScript agree. Used by bench/bench_seg.sh."""
import json, sys, time
import torch
import torch.nn.functional as F

path = sys.argv[1]
card = json.load(open(path.rsplit(".", 1)[0] + ".json"))
H, W = card["input_height"], card["input_width"]
torch.set_num_threads(1)
ts = torch.jit.load(path).eval()
p = {n: t.detach() for n, t in list(ts.named_parameters()) + list(ts.named_buffers())}
bn = card["arch"]["batch_norm"]


def conv_relu(x, n):
    x = F.conv2d(x, p[n + "__conv__weight"], p.get(n + "__conv__bias"), padding=1)
    if bn:
        x = F.batch_norm(x, p[n + "__bn__running_mean"], p[n + "__bn__running_var"],
                         p[n + "__bn__weight"], p[n + "__bn__bias"], False, 0.0, 1e-5)
    return F.relu(x)


def dec(x, n):
    x = conv_relu(x, n + "__conv_relu")
    return F.relu(F.conv_transpose2d(x, p[n + "__up__weight"], p[n + "__up__bias"], stride=2,
                                     padding=1, output_padding=1))


def unet11(x):
    x = (x - p["mean"]) / p["std"]
    pool = lambda t: F.max_pool2d(t, 2)
    e1 = conv_relu(x, "conv1")
    e2 = conv_relu(pool(e1), "conv2")
    e3 = conv_relu(conv_relu(pool(e2), "conv3s"), "conv3")
    e4 = conv_relu(conv_relu(pool(e3), "conv4s"), "conv4")
    e5 = conv_relu(conv_relu(pool(e4), "conv5s"), "conv5")
    c = dec(pool(e5), "center")
    d5 = dec(torch.cat([c, e5], 1), "dec5")
    d4 = dec(torch.cat([d5, e4], 1), "dec4")
    d3 = dec(torch.cat([d4, e3], 1), "dec3")
    d2 = dec(torch.cat([d3, e2], 1), "dec2")
    d1 = conv_relu(torch.cat([d2, e1], 1), "dec1")
    return F.conv2d(d1, p["final__weight"], p["final__bias"])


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
