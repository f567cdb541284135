#!/bin/sh
# make run: the whole simulated procedure on this host, end to end, in real time.
#   1. the synthetic patient's images (pcnl-phantom: a prone right-kidney CT segmentation in LPS,
#      specs/imaging-anatomy.md §5) and their distance fields (pcnl-anatomy import)
#   2. plan the access path on them (pcnl-plan) in the image frame; the three slices with the path
#      (pcnl-anatomy plot)
#   3. the three setup steps on the simulated box (pcnld, virtual time): tool calibration (8 pivot
#      poses in the divot), registration (the fit fiducials), verification (the check fiducial),
#      saved to calibration.toml and registration.toml; then an expert's demonstration
#   4. build the guidance field from it (pcnl-field)
#   5. start meca500-sim on loopback and pcnld with the simulated Falcon, operator and CAN node
#   6. from the console (pcnl-step): the calibration and the verified registration that step 3's
#      setup saved (calibrate use, register use: the same simulated phantom and tool), then step
#      the four phases: incision, puncture, navigation, retraction
#   7. the per-phase report and the plots (pcnl-log)
# The patient lies on the table as [sim.phantom] places it (its LPS frame turned so that the skin
# over the lower pole faces up, then a seeded random turn and shift the registration must find);
# the simulated box hides that placement and the true tool, and `sim truth` shows the estimates
# against them. The tick guards the tip and the shaft against the images' safety field once the
# registration has taken it into the robot's frame. Everything goes under out/run/.
set -eu
BIN=${1:-build/release/bin}
OUT=${OUT:-out/run}
start=$(date +%s.%N)
rm -rf "$OUT" && mkdir -p "$OUT"
sim_pid=""; ctl_pid=""
cleanup() {
  [ -n "$ctl_pid" ] && kill "$ctl_pid" 2>/dev/null || true
  [ -n "$sim_pid" ] && kill "$sim_pid" 2>/dev/null || true
}
trap cleanup EXIT INT TERM
step() { printf '\n== %s\n' "$*"; }

step "1/7 the synthetic patient's images (pcnl-phantom) and their distance fields (pcnl-anatomy import)"
PAT=$OUT/patient
"$BIN/pcnl-phantom" --out "$PAT" --format nrrd | tail -n 3
IMG=$PAT/phantom.toml
"$BIN/pcnl-anatomy" import --labels "$IMG" --out "$PAT/phantom.sdf" | tail -n 12

# A box config beside the patient that names it (the other files: config/), and the patient's
# placement on the table: its LPS axes in the robot's base frame (x lateral-medial, posterior and
# superior: the skin of the flank over the lower pole faces up, superior along +y).
CFG=$(cd config && pwd)
mkdir -p "$OUT/box"
sed -e "s|^robot *=.*|robot    = \"$CFG/meca500.toml\"|" -e "s|^safety *=.*|safety   = \"$CFG/safety.toml\"|" \
    -e "s|^bending *=.*|bending  = \"$CFG/bending.toml\"|" -e "s|^scenario *=.*|scenario = \"$(pwd)/$IMG\"|" \
    -e 's|^\[sim.phantom\].*|&\
image_x_in_base = [-0.609385, -0.229993, -0.758784]   # the placement of the patient on the table (make run)\
image_y_in_base = [-0.792874, 0.176767, 0.583184]\
image_origin_mm = [149.3, 36.1, -33.9]|' \
    config/sim.toml > "$OUT/box/sim.toml"
cp config/field.toml config/registration.toml "$OUT/box/"
BOX=$OUT/box/sim.toml

# The setup steps as console lines (pcnld --script and pcnl-step take the same): 8 pivot poses in
# the divot, each fit fiducial, the check fiducial nearest the stone (the first listed), then the
# truth the simulated box hides.
fiducials() {  # role → the names of the scenario's fiducials with that role, one a line
  awk -v want="$1" '/^\[\[fiducial\]\]/ { if (n != "" && r == want) print n; n = ""; r = ""; inf = 1; next }
       /^\[/ { if (inf && n != "" && r == want) print n; inf = 0; n = ""; r = "" }
       inf && /^name *=/ { sub(/^name *= *"/, ""); sub(/".*/, ""); n = $0 }
       inf && /^role *=/ { sub(/^role *= *"/, ""); sub(/".*/, ""); r = $0 }
       END { if (inf && n != "" && r == want) print n }' "$IMG"
}
ABS=$(pwd)/$OUT
setup_lines() {
  echo "setup"
  for k in 0 1 2 3 4 5 6 7; do printf 'sim touch divot %s\nwait still 120\ncalibrate add\n' "$k"; done
  echo "calibrate solve"
  # the two-point axis (specs/registration.md §2.2 B): the needle slid 40 mm through its clamp
  echo "calibrate axis start 40"
  for k in 100 101 102 103 104 105 106 107; do printf 'sim touch divot %s\nwait still 120\ncalibrate add\n' "$k"; done
  echo "calibrate axis solve"
  echo "calibrate save $ABS/calibration.toml"; echo "step"
  fiducials fit | while IFS= read -r f; do printf 'sim touch %s\nwait still 120\nregister touch %s\n' "$f" "$f"; done
  echo "register solve"; echo "step"
  c=$(fiducials check | head -n 1)
  printf 'sim touch %s\nwait still 120\nregister verify %s\n' "$c" "$c"
  echo "register save $ABS/registration.toml"
  echo "sim truth"; echo "step"; echo "wait Standby 10"
}
setup_lines > "$OUT/setup.lines"

step "2/7 planning the access path on the images (pcnl-plan plan $IMG, in the image frame)"
"$BIN/pcnl-plan" plan "$IMG" --out "$OUT/plan" | tail -n 4
PATH_FILE=$OUT/plan/path.toml
CAND=$(sed -n 's/^candidate = \([0-9]*\)$/\1/p' "$PATH_FILE")
"$BIN/pcnl-anatomy" plot "$IMG" --path "$PATH_FILE" --view prone --out "$OUT/plan/slices.png"

step "3/7 setup (tool calibration, registration, verification) and an expert's demonstration on the simulated box (virtual time)"
{ echo "wait Standby 10"; cat "$OUT/setup.lines"; sed "s/@CANDIDATE@/$CAND/" tools/pcnld/demo.script; } > "$OUT/demo.script"
"$BIN/pcnld" --config "$BOX" --virtual-time --operator expert --seed 7 --path "$PATH_FILE" \
  --socket "" --log "$OUT/demo.log" --demo-dir "$OUT/demos" --script "$OUT/demo.script" > "$OUT/demo.out" 2>&1 ||
  { cat "$OUT/demo.out"; exit 1; }
grep -E "demonstration|stopped|^(ok|refused:) (calibrate solve|calibrate axis solve|register solve|register verify|sim truth)" "$OUT/demo.out"

step "4/7 the guidance field from the demonstration (pcnl-field build)"
"$BIN/pcnl-field" build --demos "$OUT/demos/demo-001.csv" --out "$OUT/field.bin" | tail -n 2

step "5/7 meca500-sim on loopback, pcnld on real time (simulated Falcon + novice operator, CAN node)"
"$BIN/meca500-sim" --port 0 --interval-s 0.001 > "$OUT/meca500-sim.out" 2>&1 &
sim_pid=$!
for _ in $(seq 50); do grep -q '^port ' "$OUT/meca500-sim.out" 2>/dev/null && break; sleep 0.1; done
PORT=$(sed -n 's/^port \([0-9]*\)$/\1/p' "$OUT/meca500-sim.out")
[ -n "$PORT" ] || { cat "$OUT/meca500-sim.out"; echo "run: meca500-sim did not start"; exit 1; }
echo "meca500-sim listening on 127.0.0.1:$PORT"
SOCK=$OUT/pcnld.sock
"$BIN/pcnld" --config "$BOX" --arm "127.0.0.1:$PORT" --path "$PATH_FILE" --field "$OUT/field.bin" \
  --socket "$SOCK" --log "$OUT/procedure.log" --route-out "$OUT/route.csv" > "$OUT/pcnld.out" 2>&1 &
ctl_pid=$!

step "6/7 setup from step 3's files, then the procedure, from the console (pcnl-step --socket $SOCK)"
ST="$BIN/pcnl-step --socket $SOCK --timeout 10"
for _ in $(seq 100); do [ -S "$SOCK" ] && break; sleep 0.1; done
$ST "wait Standby 30"
echo "(setup: the calibration and the verified registration of step 3, on the same simulated phantom)"
$ST setup "calibrate use $ABS/calibration.toml" "register use $ABS/registration.toml" step "wait Standby 10" \
  > "$OUT/setup.out" 2>&1 || { cat "$OUT/setup.out"; exit 1; }
grep -E "^(ok|refused|error) (calibrate|register)" "$OUT/setup.out" | sed 's/^/  /' | cut -c1-400
$ST "select-path $CAND" step "wait AwaitIncision 60"
echo "(the surgeon makes the incision at the entry point, then steps)"
$ST step "wait AtCalyx 60" step "wait Teleop 30"
echo "(the novice steers the tip to the stone with the guidance field)"
sleep 6
$ST status | sed -n '1,12p'
echo "(at the stone: the estimates against the simulated truth)"
$ST "sim truth"
$ST step "wait Complete 60"
kill "$ctl_pid"; wait "$ctl_pid" 2>/dev/null || true; ctl_pid=""
grep -E "stopped|real time|up \(" "$OUT/pcnld.out" || true

step "7/7 the per-phase report (pcnl-log report $OUT/procedure.log)"
"$BIN/pcnl-log" report "$OUT/procedure.log" --path "$PATH_FILE" --scenario "$IMG" --registration "$OUT/registration.toml" \
  --route "$OUT/route.csv" --plot "$OUT"
end=$(date +%s.%N)
secs=$(awk -v a="$start" -v b="$end" 'BEGIN { printf "%.0f", b - a }')
printf '\nmake run: done in %s s; log, report plots and plan under %s/\n' "$secs" "$OUT"
