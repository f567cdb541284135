#!/bin/sh
# make run: the whole simulated procedure on this host, end to end, in real time.
#   1. plan the phantom's access path (pcnl-plan)
#   2. record an expert's demonstration on the simulated box (pcnld, virtual time)
#   3. build the guidance field from it (pcnl-field)
#   4. start meca500-sim on loopback and pcnld with the simulated Falcon, operator and CAN node
#   5. step the four phases from the console (pcnl-step): incision, puncture, navigation, retraction
#   6. the per-phase report and the plots (pcnl-log)
# Everything goes under out/run/.
set -eu
BIN=${1:-build/release/bin}
OUT=${OUT:-out/run}
SCEN=config/scenarios/phantom.toml
start=$(date +%s.%N)
rm -rf "$OUT" && mkdir -p "$OUT"
sim_pid=""; ctl_pid=""
cleanup() {
  [ -n "$ctl_pid" ] && kill "$ctl_pid" 2>/dev/null || true
  [ -n "$sim_pid" ] && kill "$sim_pid" 2>/dev/null || true
}
trap cleanup EXIT INT TERM
step() { printf '\n== %s\n' "$*"; }

step "1/6 planning the access path (pcnl-plan plan $SCEN)"
"$BIN/pcnl-plan" plan "$SCEN" --out "$OUT/plan" | tail -n 3
PATH_FILE=$OUT/plan/path.toml
CAND=$(sed -n 's/^candidate = \([0-9]*\)$/\1/p' "$PATH_FILE")

step "2/6 an expert's demonstration on the simulated box (virtual time)"
sed "s/@CANDIDATE@/$CAND/" tools/pcnld/demo.script > "$OUT/demo.script"
"$BIN/pcnld" --config config/sim.toml --virtual-time --operator expert --seed 7 --path "$PATH_FILE" \
  --socket "" --log "$OUT/demo.log" --demo-dir "$OUT/demos" --script "$OUT/demo.script" > "$OUT/demo.out" 2>&1 ||
  { cat "$OUT/demo.out"; exit 1; }
grep -E "demonstration|stopped" "$OUT/demo.out"

step "3/6 the guidance field from the demonstration (pcnl-field build)"
"$BIN/pcnl-field" build --demos "$OUT/demos/demo-001.csv" --out "$OUT/field.bin" | tail -n 2

step "4/6 meca500-sim on loopback, pcnld on real time (simulated Falcon + novice operator, CAN node)"
"$BIN/meca500-sim" --port 0 --interval-s 0.001 > "$OUT/meca500-sim.out" 2>&1 &
sim_pid=$!
for _ in $(seq 50); do grep -q '^port ' "$OUT/meca500-sim.out" 2>/dev/null && break; sleep 0.1; done
PORT=$(sed -n 's/^port \([0-9]*\)$/\1/p' "$OUT/meca500-sim.out")
[ -n "$PORT" ] || { cat "$OUT/meca500-sim.out"; echo "run: meca500-sim did not start"; exit 1; }
echo "meca500-sim listening on 127.0.0.1:$PORT"
SOCK=$OUT/pcnld.sock
"$BIN/pcnld" --config config/sim.toml --arm "127.0.0.1:$PORT" --path "$PATH_FILE" --field "$OUT/field.bin" \
  --socket "$SOCK" --log "$OUT/procedure.log" --route-out "$OUT/route.csv" > "$OUT/pcnld.out" 2>&1 &
ctl_pid=$!

step "5/6 stepping the procedure from the console (pcnl-step --socket $SOCK)"
ST="$BIN/pcnl-step --socket $SOCK --timeout 10"
for _ in $(seq 100); do [ -S "$SOCK" ] && break; sleep 0.1; done
$ST "wait Standby 30" "select-path $CAND" step "wait AwaitIncision 60"
echo "(the surgeon makes the incision at the entry point, then steps)"
$ST step "wait AtCalyx 60" step "wait Teleop 30"
echo "(the novice steers the tip to the stone with the guidance field)"
sleep 6
$ST status | sed -n '1,12p'
$ST step "wait Complete 60"
kill "$ctl_pid"; wait "$ctl_pid" 2>/dev/null || true; ctl_pid=""
grep -E "stopped|real time|up \(" "$OUT/pcnld.out" || true

step "6/6 the per-phase report (pcnl-log report $OUT/procedure.log)"
"$BIN/pcnl-log" report "$OUT/procedure.log" --path "$PATH_FILE" --scenario "$SCEN" --route "$OUT/route.csv" --plot "$OUT"
end=$(date +%s.%N)
secs=$(awk -v a="$start" -v b="$end" 'BEGIN { printf "%.0f", b - a }')
printf '\nmake run: done in %s s; log, report plots and plan under %s/\n' "$secs" "$OUT"
