#!/usr/bin/env bash
# gsview's frame rate at 1024² (issue target: a 6,890-Gaussian human at >= 24 FPS interactive): the headless
# OSMesa path and, under Xvfb when xvfb-run is installed, a real GLFW window — 120 frames each with the camera
# turning 360°, for the seed's 6,890 Gaussians and the free body's 13,718 vertices. Prints one line per run
# (gsview --benchmark) and the load average, which the figures depend on (the draw is our CPU splat render).
#   bench/gsview_fps.sh [BUILD]
set -euo pipefail
BUILD=${1:-build}
T="$BUILD/tools"
export GH_DATA_DIR=${GH_DATA_DIR:-$(cd "$(dirname "$0")/.." && pwd)/data}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$T/smpl2gs/smpl2gs" --mode surface --count 6890 -o "$tmp/h6890.ply" -q
"$T/smpl2gs/smpl2gs" -o "$tmp/h13718.ply" -q
echo "load average: $(cut -d' ' -f1-3 /proc/loadavg), $(nproc) cores"
for ply in "$tmp/h6890.ply" "$tmp/h13718.ply"; do
    "$T/gsview/gsview" "$ply" --headless --benchmark 120 --size 1024
    if command -v xvfb-run >/dev/null; then
        xvfb-run -a -s "-screen 0 1280x1100x24" "$T/gsview/gsview" "$ply" --benchmark 120 --size 1024
    else
        echo "(no xvfb-run: the window run is skipped)"
    fi
done
