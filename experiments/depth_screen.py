#!/usr/bin/python3
"""Screening only: tip-depth AbsRel of exported RoboDepth models on a sequence file, each plain,
on the mirrored image, and averaged over both (geometric mean), plus the geometric mean of all
models. It mirrors eval_depth (area downscale by 2, bilinear upsampling, median inside the GT tip
mask, bins [0.04, 0.16] m) for 320x256 files and 160x128 models, so that ideas can be ranked in a
minute; anything shipped is exported (robodepth_ensemble) and scored by eval_depth.
Needs Debian's python3-torch, python3-h5py and python3-numpy (not project dependencies).
usage: depth_screen.py SEQS.h5 EVERY MODEL.pt [MODEL.pt ...]"""
import sys, h5py, numpy as np, torch, torch.nn.functional as F, time
torch.set_num_threads(1)
if len(sys.argv) < 4: sys.exit(__doc__)
data, every = sys.argv[1], int(sys.argv[2]); models = sys.argv[3:]
nets = [torch.jit.load(m).eval() for m in models]
f = h5py.File(data, 'r')['sequences']
res = {}  # (sequence, frame) -> [[tip depth plain, tip depth mirrored] per model]
gts = {}  # (sequence, frame) -> GT tip depth as eval_depth: median of valid GT depth in the tip mask
t0 = time.time()
for s in f:
    g = f[s]
    for i in range(0, g['images'].shape[0], every):
        tip = g['tip_mask'][i] > 0
        d = g['depth'][i][tip]
        d = d[np.isfinite(d) & (d > 0)]
        if d.size == 0: continue
        gts[(s, i)] = float(np.median(d))
        img = torch.from_numpy(g['images'][i]).permute(2, 0, 1)[None].float() / 255.0
        x = F.avg_pool2d(img, 2)
        xs = torch.cat([x, torch.flip(x, [3])])
        preds = []
        with torch.inference_mode():
            for n in nets:
                d = n(xs)
                d = torch.cat([d[:1], torch.flip(d[1:], [3])])
                up = F.interpolate(d, size=tip.shape, mode='bilinear', align_corners=False)[:, 0].numpy()
                preds.append([float(np.median(up[k][tip])) for k in range(2)])
        res[(s, i)] = preds
    print(s, len(res), f'{time.time()-t0:.0f}s', file=sys.stderr, flush=True)
keys = [k for k in res if 0.04 <= gts[k] <= 0.16]
def rep(name, fn):
    e = np.array([abs(fn(res[k]) - gts[k]) / gts[k] for k in keys]); g = np.array([gts[k] for k in keys])
    b = [100 * e[(g >= lo) & ((g < hi) | (hi == 0.16))].mean() for lo, hi in [(0.04, 0.08), (0.08, 0.12), (0.12, 0.16)]]
    print(f'{name:60s} {100*e.mean():6.2f} %  bins ' + ' / '.join(f'{x:.2f}' for x in b) + f'  ({len(keys)} frames)')
gm = lambda v: float(np.exp(np.mean(np.log(v))))
for j, m in enumerate(models):
    rep(m + ' plain', lambda p, j=j: p[j][0])
    rep(m + ' mirrored', lambda p, j=j: p[j][1])
    rep(m + ' mean of both', lambda p, j=j: gm(p[j]))
if len(models) > 1:
    rep('ensemble plain', lambda p: gm([q[0] for q in p]))
    rep('ensemble flip-TTA', lambda p: gm([x for q in p for x in q]))
