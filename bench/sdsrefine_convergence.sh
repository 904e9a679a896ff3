#!/usr/bin/env bash
# issue #10's convergence figures, end to end through the real binaries: smpl2gs builds a 6,890-Gaussian body
# with random colours (the start) and the same samples in part colours (the analytic prior's mode and the
# photometric truth); sdsrefine then runs the default 4000 iterations (4 views; renders at SIZE, default 256)
# with positions fixed and free under --guide analytic, and 1000 photometric iterations against gsrender's views
# of the truth. Prints each run's PSNR and timings; with PICTURES_DIR also writes before/after front views.
# usage: bench/sdsrefine_convergence.sh [BUILD] [SIZE] [ITERS] [PICTURES_DIR]
set -euo pipefail
BUILD=${1:-build}; SIZE=${2:-256}; ITERS=${3:-4000}; PICS=${4:-}
T="$BUILD/tools"
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
"$T/smpl2gs/smpl2gs" -q -o "$W/init.ply" --mode surface --count 6890 --color random --seed 1
# The mode: the same surface samples (same seed) in part colours, so it is reachable with positions fixed.
"$T/smpl2gs/smpl2gs" -q -o "$W/mode.ply" --mode surface --count 6890 --color parts --seed 1
echo "run,psnr_db,seconds,render_backward_adam_s,guidance_s"
run() {
  local name=$1; shift
  local log="$W/$name.log"
  "$T/sdsrefine/sdsrefine" "$@" 2> "$log" || { cat "$log" >&2; exit 1; }
  local line; line=$(grep "wrote" "$log" | tail -1)
  echo "$name,$(sed -n 's/.*PSNR \([0-9.]*\) dB.*/\1/p' <<< "$line"),$(sed -n 's/.*; \([0-9.]*\) s (.*/\1/p' <<< "$line"),$(sed -n 's/.*Adam \([0-9.]*\) s,.*/\1/p' <<< "$line"),$(sed -n 's/.*guidance \([0-9.]*\) s).*/\1/p' <<< "$line")"
}
run analytic_fixed "$W/init.ply" -o "$W/analytic_fixed.ply" --prompt "a person" --guide analytic \
  --reference "$W/mode.ply" --iters "$ITERS" --size "$SIZE"
run analytic_free "$W/init.ply" -o "$W/analytic_free.ply" --prompt "a person" --guide analytic \
  --reference "$W/mode.ply" --iters "$ITERS" --size "$SIZE" --free-positions
"$T/gsrender/gsrender" -q "$W/mode.ply" -o "$W/targets" --orbit 16 --elevation 10 --radius 2.5 --size "$SIZE" --no-png
run photometric "$W/init.ply" -o "$W/photometric.ply" --guide photometric --targets "$W/targets" \
  --iters $((ITERS / 4)) --size "$SIZE"
if [ -n "$PICS" ]; then
  mkdir -p "$PICS"
  for p in init mode analytic_fixed analytic_free photometric; do
    "$T/gsrender/gsrender" -q "$W/$p.ply" -o "$W/pic_$p" --orbit 1 --elevation 10 --radius 2.6 --size 256 --bg 1,1,1 --no-exr
    cp "$W/pic_$p/0000.png" "$PICS/$p.png"
  done
fi
