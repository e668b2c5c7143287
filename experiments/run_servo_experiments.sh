#!/usr/bin/env bash
# Runs the servo_sim experiments of docs/results/control.md side by side and regenerates the
# table between the servo-table markers there, plus the figures docs/figures/servo_*.png.
#   experiments/run_servo_experiments.sh [BIN_DIR] [OUT_DIR]
# BIN_DIR defaults to build/bin (falls back to build-control/bin); OUT_DIR to runs/servo.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
BIN="${1:-$ROOT/build/bin}"
[[ -x "$BIN/servo_sim" ]] || BIN="$ROOT/build-control/bin"
OUT="${2:-$ROOT/runs/servo}"
SIM="$BIN/servo_sim"
[[ -x "$SIM" ]] || { echo "run_servo_experiments: no servo_sim in $BIN (build target servo_sim)" >&2; exit 2; }
CFG="$ROOT/configs/servo_sim.yaml"
mkdir -p "$OUT"

run() {  # name, flags...
  local name="$1"; shift
  echo "== $name: servo_sim $*"
  "$SIM" --config "${RUN_CFG:-$CFG}" --quiet --out "$OUT/$name" "$@" 2>&1 | tail -1
}

# 1. Spiral, side by side (default: 8 cm radius, 2 turns in 60 s, paper gains, 125 Hz).
for m in none ivp mrc; do run "spiral_$m" --motion spiral --orientation "$m"; done
# 1b. The same at 500 Hz, with the paper's translation-only J_fov, and a faster spiral (30 s).
for m in none ivp mrc; do run "spiral500_$m" --motion spiral --orientation "$m" --rate 500; done
for m in none ivp mrc; do run "spiralpaperJ_$m" --motion spiral --orientation "$m" --jacobian paper; done
for m in none ivp mrc; do run "spiralfast_$m" --motion spiral --orientation "$m" --duration 40; done
run spiralfast_mrc_ktheta3 --motion spiral --orientation mrc --duration 40 --k-theta 3
# 1c. MRC with an integral roll term (not in the paper), default and fast spiral.
run spiral_mrc_ki1 --motion spiral --orientation mrc --ki-theta 1
run spiralfast_mrc_ki1 --motion spiral --orientation mrc --duration 40 --ki-theta 1
# 2. Relocate (4 jumps of ~3.5 cm, 15 s each).
run relocate_125 --motion relocate --rate 125
run relocate_500 --motion relocate --rate 500
# The two overlay configs hold only what differs from the built-in defaults (= servo_sim.yaml).
RUN_CFG="$ROOT/configs/servo_sim_realistic.yaml" run relocate_realistic --motion relocate
RUN_CFG="$ROOT/configs/servo_sim_paper_si.yaml" run relocate_paper_si --motion relocate
RUN_CFG="$ROOT/configs/servo_sim_paper_si.yaml" run spiral_paper_si_mrc --motion spiral
run relocate_paperJ --motion relocate --jacobian paper
# 3. Static target.
run static_125 --motion static
run static_500 --motion static --rate 500

cp "$OUT/spiral_none/errors.png" "$ROOT/docs/figures/servo_spiral_none.png"
cp "$OUT/spiral_ivp/errors.png" "$ROOT/docs/figures/servo_spiral_ivp.png"
cp "$OUT/spiral_mrc/errors.png" "$ROOT/docs/figures/servo_spiral_mrc.png"
cp "$OUT/relocate_125/errors.png" "$ROOT/docs/figures/servo_relocate.png"
cp "$OUT/relocate_realistic/errors.png" "$ROOT/docs/figures/servo_relocate_realistic.png"

python3 - "$OUT" "$ROOT/docs/results/control.md" <<'PY'
import json, os, sys
out, doc = sys.argv[1], sys.argv[2]
rows = []
def fmt(v, nd=2):
    return "n/a" if v is None else (f"{v:.{nd}f}" if isinstance(v, float) else str(v))
for name in sorted(os.listdir(out)):
    p = os.path.join(out, name, "summary.json")
    if not os.path.exists(p):
        continue
    s = json.load(open(p))
    lo, hi = s["segments_final_depth_range_m"]
    rows.append("| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |".format(
        name, s["motion"], s["orientation"], s["image_jacobian"], s["rate_hz"],
        fmt(s["misorientation_max_deg"]), fmt(s["misorientation_mean_deg"]),
        fmt(s["segments_worst_final_error_px"], 3), f"{lo:.4f}..{hi:.4f}",
        fmt(s["max_rcm_error_m"] * 1e3, 3), fmt(s["time_to_converge_s"]),
        f'{s["peak_linear_speed_mps"]:.3f} / {s["peak_angular_speed_radps"]:.3f}',
        f'{s["control"]["tick_time_p50_us"]:.1f} / {s["control"]["tick_time_p99_us"]:.1f}', s["safety_fault"]))
table = "\n".join([
    "| run | motion | orientation | J_fov | rate [Hz] | misorient. max [deg] | mean [deg] | "
    "final 2-D err (worst segment) [px] | final depth [m] | max RCM err [mm] | "
    "time to converge [s] | peak ‖v‖ [m/s] / ‖w‖ [rad/s] | tick p50/p99 [us] | fault |",
    "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"] + rows)
text = open(doc).read() if os.path.exists(doc) else ""
b, e = "<!-- servo-table:begin -->", "<!-- servo-table:end -->"
block = f"{b}\n{table}\n{e}"
if b in text and e in text:
    text = text[:text.index(b)] + block + text[text.index(e) + len(e):]
else:
    text += "\n" + block + "\n"
open(doc, "w").write(text)
print(table)
PY
