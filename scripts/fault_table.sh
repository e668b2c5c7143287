#!/usr/bin/env bash
# The fault table of docs/deploy.md, measured: every injectable fault, RUNS times each (default
# 3), on the simulated robot with ground-truth perception (the phantom's relocate motion, one
# jump every 3 s; each fault starts 0.4 s after the first jump, while the arm moves), and from
# each run's deploy_log.csv / report.json: the detection time, the time from detection to a zero
# command, the peak commanded speed and acceleration from the fault's start to its end, the exit
# status and whether the logs are complete. Prints a Markdown table.
#
#   scripts/fault_table.sh [BUILD_DIR] [RUNS] [OUT_DIR]
source "$(dirname "$0")/lib.sh"
RUNS="${2:-3}"
OUT="${3:-$ROOT/out/fault_table}"
AT=3.4
declare -A SPEC=(
  [camera-freeze]="camera-freeze@$AT:1" [camera-disconnect]="camera-disconnect@$AT:1"
  [perception-exception]="perception-exception@$AT" [nan-tip]="nan-tip@$AT:1"
  [inf-depth]="inf-depth@$AT:1" [segment-all]="segment-all@$AT:1"
  [link-drop]="link-drop@$AT:0.1" [link-lost]="link-drop@$AT:2" [clock-back]="clock-back@$AT:0.5"
  [protective-stop]="protective-stop@$AT:1")
KINDS=(camera-freeze camera-disconnect nan-tip inf-depth segment-all link-drop perception-exception
       link-lost clock-back protective-stop)
mkdir -p "$OUT"
for kind in "${KINDS[@]}"; do
  for ((i = 1; i <= RUNS; i++)); do
    dir="$OUT/${kind}_$i"
    rm -rf "$dir"
    set +e
    "$BIN/deploy" --quiet --perception gt --motion relocate --relocate-period 3 --duration 6 \
      --seed "$i" --inject "${SPEC[$kind]}" --out "$dir" > "$dir.txt" 2>&1
    echo $? > "$dir.rc"
    set -e
  done
done
python3 - "$OUT" "$RUNS" "$AT" "${KINDS[@]}" <<'PY'
import csv, json, math, sys
out, runs, at, kinds = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), sys.argv[4:]
INVALID, BACKEND, CLOCK, STOPPING = 1, 2, 4, 8
detect_bit = {"perception-exception": STOPPING, "link-drop": BACKEND, "link-lost": BACKEND,
              "clock-back": CLOCK, "protective-stop": BACKEND}
outcome = {"link-drop": "hold (no command sent)", "perception-exception": "stop, exit 1",
           "link-lost": "stop, exit 1", "clock-back": "stop, exit 1",
           "protective-stop": "stop, exit 1"}
def norm(r, keys): return math.sqrt(sum(float(r[k]) ** 2 for k in keys))
V, W = ["cmd_vx", "cmd_vy", "cmd_vz"], ["cmd_wx", "cmd_wy", "cmd_wz"]
print("| fault (`--inject`) | outcome | runs | detection [ms] | detection -> zero command [ms] "
      "| peak speed [m/s] / [rad/s] | peak accel [m/s^2] / [rad/s^2] | exit status | logs complete |")
print("|---|---|---|---|---|---|---|---|---|")
for kind in kinds:
    det, zero, pv, pw, av, aw, rcs, complete = [], [], 0, 0, 0, 0, set(), 0
    for i in range(1, runs + 1):
        d = f"{out}/{kind}_{i}"
        rcs.add(int(open(d + ".rc").read()))
        rows = list(csv.DictReader(open(d + "/deploy_log.csv")))
        rep = json.load(open(d + "/report.json"))
        frames = list(csv.DictReader(open(d + "/perception_log.csv")))
        dt = 1.0 / rep["rate_hz"]
        ok = len(rows) == rep["control"]["ticks"] and len(frames) == rep["perception"]["frames_processed"]
        complete += ok
        bit = detect_bit.get(kind, INVALID)
        k0 = int(round(at / dt))  # the sim's records are one period apart: index = own clock
        kd = next((k for k in range(k0, len(rows)) if int(float(rows[k]["events"])) & bit), None)
        if kd is None:
            continue
        det.append((kd - k0) * dt * 1e3)
        kz = next((k for k in range(kd, len(rows)) if norm(rows[k], V + W) == 0.0), None)
        zero.append((kz - kd) * dt * 1e3 if kz is not None else float("nan"))
        dur = float(rep["injected_faults"][0].split(":")[-1]) if ":" in rep["injected_faults"][0] else 1.0
        k1 = min(len(rows), int(round((at + dur) / dt)) + 1)
        for k in range(k0, k1):
            pv, pw = max(pv, norm(rows[k], V)), max(pw, norm(rows[k], W))
            # A tick without robot state commands nothing (the arm halts on its own); the tick
            # after it starts from rest, so its step from zero is a commanded acceleration.
            if k > 0 and not (int(float(rows[k]["events"])) & BACKEND):
                dv = math.sqrt(sum((float(rows[k][c]) - float(rows[k - 1][c])) ** 2 for c in V))
                dw = math.sqrt(sum((float(rows[k][c]) - float(rows[k - 1][c])) ** 2 for c in W))
                av, aw = max(av, dv / dt), max(aw, dw / dt)
    f = lambda v: f"{v:.0f}"
    print(f"| {kind} | {outcome.get(kind, 'hold')} | {runs} "
          f"| {f(sum(det)/len(det)) if det else 'n/a'} (max {f(max(det)) if det else 'n/a'}) "
          f"| {f(sum(zero)/len(zero)) if zero else 'n/a'} (max {f(max(zero)) if zero else 'n/a'}) "
          f"| {pv:.4f} / {pw:.4f} | {av:.3f} / {aw:.3f} | {', '.join(map(str, sorted(rcs)))} "
          f"| {complete}/{runs} |")
PY
