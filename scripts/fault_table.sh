#!/usr/bin/env bash
# The fault table of docs/deploy.md, measured: every injectable fault, RUNS times each (default
# 3), on the simulated robot with ground-truth perception (the phantom's relocate motion, one
# jump every 3 s; each fault starts 0.4 s after the first jump, while the arm moves), and from
# each run's deploy_log.csv / report.json: the detection time, the time from detection to a zero
# command, the peak commanded speed and acceleration from the fault's start to its end, the exit
# status and whether the logs are complete. Prints a Markdown table.
#
#   scripts/fault_table.sh [BUILD_DIR] [RUNS] [OUT_DIR]
#   FAULTS="udp-burst nan-tip" scripts/fault_table.sh ...   (only these rows)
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
UDP_BURST=1
if [ -n "${FAULTS:-}" ]; then
  read -ra wanted <<< "$FAULTS"
  KINDS=()
  UDP_BURST=0
  for k in "${wanted[@]}"; do
    if [ "$k" = udp-burst ]; then UDP_BURST=1; elif [ -n "${SPEC[$k]:-}" ]; then KINDS+=("$k")
    else echo "fault_table.sh: unknown fault '$k' in FAULTS" >&2; exit 2; fi
  done
fi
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

# udp-burst: deploy's UDP link to the ROS-side receiver (--backend udp, a dry run: nothing comes
# back into deploy) carries nine malformed datagrams before every tip packet for 1 s. A receiver
# written from include/lapfov/robot/udp_bridge.hpp's Python recipe listens; the row gives what it
# refused and received against report.json's udp_malformed / udp_sent, deploy's exit status, and
# the logs' completeness. The motion columns do not apply (no robot is driven).
[ "$UDP_BURST" = 1 ] || exit 0
for ((i = 1; i <= RUNS; i++)); do
  dir="$OUT/udp-burst_$i"
  rm -rf "$dir" "$dir.port"
  python3 - "$dir.port" "$dir.rx.json" <<'PY' &
import json, math, socket, struct, sys, zlib
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
s.bind(("127.0.0.1", 0))
s.settimeout(20.0)  # until deploy has started sending
open(sys.argv[1], "w").write(str(s.getsockname()[1]))
counts, seqs = {}, []
while True:
    try:
        d = s.recv(2048)
    except socket.timeout:
        break
    s.settimeout(2.0)  # then until it has gone quiet
    if len(d) != 76:
        why = "truncated" if len(d) < 76 else "bad_length"
    else:
        magic, ver, length, seq, *f, status, crc = struct.unpack("<4sHHIdddddddII", d)
        why = ("bad_magic" if magic != b"LFTP" else
               "bad_checksum" if zlib.crc32(d[:72]) != crc else
               "bad_version" if ver != 1 else "bad_length" if length != 76 else
               "non_finite" if not all(map(math.isfinite, f)) else "ok")
        if why == "ok":
            seqs.append(seq)
    counts[why] = counts.get(why, 0) + 1
json.dump({"counts": counts, "in_order": seqs == sorted(set(seqs))}, open(sys.argv[2], "w"))
PY
  for _ in $(seq 100); do [ -s "$dir.port" ] && break; sleep 0.1; done
  set +e
  "$BIN/deploy" --quiet --perception gt --backend udp --udp-port "$(cat "$dir.port")" \
    --duration 6 --camera-rate 15 --seed "$i" --inject "udp-burst@$AT:1" --out "$dir" \
    > "$dir.txt" 2>&1
  echo $? > "$dir.rc"
  set -e
  wait
done
python3 - "$OUT" "$RUNS" <<'PY'
import csv, json, sys
out, runs = sys.argv[1], int(sys.argv[2])
rcs, complete, refused, malformed, got, sent, ordered = set(), 0, 0, 0, 0, 0, True
for i in range(1, runs + 1):
    d = f"{out}/udp-burst_{i}"
    rcs.add(int(open(d + ".rc").read()))
    rep = json.load(open(d + "/report.json"))
    rx = json.load(open(d + ".rx.json"))
    rows = list(csv.DictReader(open(d + "/deploy_log.csv")))
    frames = list(csv.DictReader(open(d + "/perception_log.csv")))
    complete += (len(rows) == rep["control"]["ticks"]
                 and len(frames) == rep["perception"]["frames_processed"])
    refused += sum(v for k, v in rx["counts"].items() if k != "ok")
    got += rx["counts"].get("ok", 0)
    malformed += rep["perception"]["udp_malformed"]
    sent += rep["perception"]["udp_sent"]
    ordered = ordered and rx["in_order"]
print(f"| udp-burst | receiver: {refused}/{malformed} malformed refused, {got}/{sent} valid "
      f"received{' in order' if ordered else ', OUT OF ORDER'}; deploy unaffected | {runs} "
      f"| n/a | n/a | n/a | n/a | {', '.join(map(str, sorted(rcs)))} | {complete}/{runs} |")
PY
