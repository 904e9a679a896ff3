#!/usr/bin/env bash
# make demo: a posed body → 3D Gaussians → renders. Writes out/demo/{pose.npz, human.ply, human_surface.ply,
# body.ply} and out/demo/views/ (8 orbit views as PNG/EXR, cameras.json) with a turntable video.
set -euo pipefail
BUILD=${1:-build}
OUT=${2:-out/demo}
ROOT=$(cd "$(dirname "$0")/.." && pwd)
PY="$ROOT/.venv/bin/python"
mkdir -p "$OUT"
export GH_DATA_DIR="$ROOT/data"

# Two poses in the SMPL convention (axis-angle, radians): standing relaxed, and raising both arms.
"$PY" - "$OUT/pose.npz" <<'PY'
import sys
import numpy as np
poses = np.zeros((2, 72), np.float32)
L_SHOULDER, R_SHOULDER, L_ELBOW, R_ELBOW = 16, 17, 18, 19
poses[0, 3 * L_SHOULDER + 2] = -np.radians(75)   # arms hang at the sides ("do nothing")
poses[0, 3 * R_SHOULDER + 2] = np.radians(75)
poses[1, 3 * L_SHOULDER + 2] = np.radians(70)    # raise both arms
poses[1, 3 * R_SHOULDER + 2] = -np.radians(70)
poses[1, 3 * L_ELBOW + 2] = np.radians(10)
poses[1, 3 * R_ELBOW + 2] = -np.radians(10)
np.savez(sys.argv[1], poses=poses, betas=np.zeros((2, 10), np.float32), trans=np.zeros((2, 3), np.float32),
         text=np.array("a person raises both arms"))
PY

"$BUILD/tools/smpl2gs/smpl2gs" "$OUT/pose.npz" --index 1 -o "$OUT/human.ply" --mesh-out "$OUT/body.ply"
"$BUILD/tools/smpl2gs/smpl2gs" "$OUT/pose.npz" --index 1 --mode surface --count 100000 --color parts \
  -o "$OUT/human_surface.ply"
"$BUILD/tools/gsrender/gsrender" "$OUT/human_surface.ply" -o "$OUT/views" --orbit 8 --elevation 15 --radius 3.2 \
  --size 512 --bg 1,1,1 --video "$OUT/turntable.mp4"
echo "demo: wrote $OUT/human.ply (one Gaussian per vertex), $OUT/human_surface.ply (100K surface Gaussians," \
     "part colours), $OUT/body.ply (posed mesh), $OUT/views/ (renders) and $OUT/turntable.mp4"
