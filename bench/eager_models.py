"""The shipped networks written out in PyTorch eager (functional, on the tensors of an exported
TorchScript file): the reference a research script would run. Used by bench/bench_seg_eager.py
and bench/bench_perception_eager.py, which check them against the TorchScript graph."""
import json

import torch
import torch.nn.functional as F


def load(path):
    """(tensors by TorchScript attribute name, model card, torch.jit module) of an exported model."""
    card = json.load(open(path.rsplit(".", 1)[0] + ".json"))
    ts = torch.jit.load(path).eval()
    p = {n: t.detach() for n, t in list(ts.named_parameters()) + list(ts.named_buffers())}
    return p, card, ts


def _bn(x, p, n):
    return F.batch_norm(x, p[n + "__running_mean"], p[n + "__running_var"], p[n + "__weight"],
                        p[n + "__bias"], False, 0.0, 1e-5)


def unet11(p, card):
    """UNet11 (lapfov::perception::UNet11): RGB [0,1] -> logits."""
    bn = card["arch"]["batch_norm"]

    def conv_relu(x, n):
        x = F.conv2d(x, p[n + "__conv__weight"], p.get(n + "__conv__bias"), padding=1)
        return F.relu(_bn(x, p, n + "__bn") if bn else x)

    def dec(x, n):
        x = conv_relu(x, n + "__conv_relu")
        return F.relu(F.conv_transpose2d(x, p[n + "__up__weight"], p[n + "__up__bias"], stride=2,
                                         padding=1, output_padding=1))

    def forward(x):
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

    return forward


def robodepth(p, card):
    """RoboDepth (lapfov::perception::DepthNet::forward_depth): RGB [0,1] -> depth [m]."""
    dmin, dmax = card["dmin_m"], card["dmax_m"]

    def block(x, n):
        y = F.relu(_bn(F.conv2d(x, p[n + "__conv1__weight"], stride=_stride(n), padding=1), p,
                       n + "__bn1"))
        y = _bn(F.conv2d(y, p[n + "__conv2__weight"], padding=1), p, n + "__bn2")
        if n + "__down__weight" in p:
            x = _bn(F.conv2d(x, p[n + "__down__weight"], stride=_stride(n)), p, n + "__down_bn")
        return F.relu(y + x)

    def _stride(n):
        return 2 if n.endswith("__0") and not n.startswith("layer1") else 1

    def rconv(x, n):  # 3x3, reflection padding
        return F.conv2d(F.pad(x, (1, 1, 1, 1), mode="reflect"), p[n + "__weight"], p[n + "__bias"])

    def forward(x):
        x = (x - 0.45) / 0.225
        x = F.relu(_bn(F.conv2d(x, p["stem_conv__weight"], stride=2, padding=3), p, "stem_bn"))
        feats = [x]
        x = F.max_pool2d(x, 3, 2, 1)
        for layer in ("layer1", "layer2", "layer3", "layer4"):
            x = block(block(x, layer + "__0"), layer + "__1")
            feats.append(x)
        x = feats[4]
        for i in range(4, -1, -1):
            x = F.interpolate(F.elu(rconv(x, f"upconv0_{i}")), scale_factor=2.0, mode="nearest")
            if i > 0:
                x = torch.cat([x, feats[i - 1]], 1)
            x = F.elu(rconv(x, f"upconv1_{i}"))
        disp = torch.sigmoid(rconv(x, "dispconv_0"))
        return dmin * dmax / (dmin + (dmax - dmin) * disp)

    return forward
