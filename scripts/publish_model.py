#!/usr/bin/env python3
"""Copy a trained model (TorchScript + card) to weights/ and record its test metrics.

The card keeps every field the trainer wrote (sha256 included: the file is copied byte for byte);
model_file is renamed and the evaluation is added: an eval_seg metrics.json goes under
"test_metrics" (its per-set list), an eval_depth depth_eval.json under "metrics"/"test"
(its methods, data and mask sources).

Paths are recorded relative to the repository root, so a card never names a machine's folders:
an absolute path inside the checkout becomes e.g. "runs/seg_tip/phantom", one inside the shared
folder beside it "../shared/data/real/cholecseg8k_video01". A card that still names an absolute
path outside both (e.g. a work folder under the system temp folder) is refused: rerun the training
with its work folder inside the checkout (runs/ is ignored by git).
"""
import argparse, hashlib, json, os, re, shutil, sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def repo_relative(value, where, bad):
    """Card value with every absolute path made relative to ROOT (a path is any word of a string
    that starts with '/', up to a space, comma, semicolon or bracket); paths outside ROOT and its
    parent go to bad."""
    if isinstance(value, dict):
        return {k: repo_relative(v, f"{where}/{k}", bad) for k, v in value.items()}
    if isinstance(value, list):
        return [repo_relative(v, f"{where}[{i}]", bad) for i, v in enumerate(value)]
    if not isinstance(value, str):
        return value

    def relative(m):
        path = m.group(2)
        rel = os.path.relpath(os.path.normpath(path), ROOT)
        if rel.startswith(os.pardir + os.sep + os.pardir) or rel == os.pardir + os.sep + os.pardir:
            bad.append(f"{where}: {path}")
            return m.group(0)
        return m.group(1) + rel

    return re.sub(r"(^|[\s(,;])(/[^\s,;()]+)", relative, value)


ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
ap.add_argument("src"), ap.add_argument("dst")
ap.add_argument("--eval", action="append", default=[],
                help="eval_seg metrics.json or eval_depth depth_eval.json to record (repeatable: "
                     "the eval_seg sets of every file are listed)")
ap.add_argument("--data", help="training data description")
a = ap.parse_args()
card_src = os.path.splitext(a.src)[0] + ".json"
card = json.load(open(card_src))
sha = hashlib.sha256(open(a.src, "rb").read()).hexdigest()
if sha != card["sha256"]:
    sys.exit(f"{a.src}: sha256 {sha} does not match {card_src}")
card["model_file"] = os.path.basename(a.dst)
if a.data:
    card.setdefault("training", {})["data_description"] = a.data
if a.eval:
    card.pop("test_metrics", None)
for path in a.eval:
    ev = json.load(open(path))
    if "sets" in ev:  # eval_seg
        card.setdefault("test_metrics", []).extend(ev["sets"])
    elif "methods" in ev:  # eval_depth
        keep = ("data", "every", "frames_evaluated", "tip_mask_source", "tool_mask_source", "methods")
        card.setdefault("metrics", {})["test"] = {k: ev[k] for k in keep if k in ev}
    else:
        sys.exit(f"{path}: neither an eval_seg nor an eval_depth report")
outside = []
card = repo_relative(card, "", outside)
if outside:
    sys.exit(f"{card_src}: absolute path outside the checkout, not written to a card: {outside[0]} "
             f"(train and evaluate with work folders inside {ROOT}, e.g. runs/)")
os.makedirs(os.path.dirname(os.path.abspath(a.dst)), exist_ok=True)
if os.path.abspath(a.src) != os.path.abspath(a.dst):
    shutil.copyfile(a.src, a.dst)
with open(os.path.splitext(a.dst)[0] + ".json", "w") as f:
    json.dump(card, f, indent=2, sort_keys=True)
    f.write("\n")
print(f"{a.dst} ({os.path.getsize(a.dst)} bytes, sha256 {sha[:12]}...)")
