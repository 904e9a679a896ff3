#!/usr/bin/env bash
# make reproduce: the seed papers' tables, our analogues, regenerated from scratch by the project's binaries into
# OUTDIR/report.md (tables, PNG plots, the machine, the command behind every number). docs/reproduce.md.
#   scripts/reproduce.sh BUILD OUTDIR
# Environment (each optional; docs/reproduce.md):
#   REPRODUCE_QUICK=1        reduced sizes (the CTest test; ≤ 2–3 min on 2 cores); unset: the full run
#   REPRODUCE_CORPUS=F.npz   a corpus (motiongen corpus --amass … --humanml3d …): its test split is "real"
#   REPRODUCE_MODELS=DIR     motiongen / fuse weights trained on it (motiongen train, fuse train)
#   GUIDANCE_URL=URL         a model server for sdsrefine --guide remote (GUIDANCE_MODEL, default sds)
#   CLIP_URL=URL             a model server with a CLIP model for evalfid clip (CLIP_MODEL, default clip)
# Exit codes: 0 success, 1 a bad variable or a failed stage (one line on stderr), 2 usage.
set -euo pipefail
if [ $# -ne 2 ]; then
  echo "usage: scripts/reproduce.sh BUILD OUTDIR" >&2
  exit 2
fi
BUILD=$1; OUTDIR=$2
ROOT=$(cd "$(dirname "$0")/.." && pwd)
die() { echo "reproduce: $*" >&2; exit 1; }

for t in tools/partparse/partparse tools/motiongen/motiongen tools/fuse/fuse tools/evalfid/evalfid \
         tools/smpl2gs/smpl2gs tools/gsrender/gsrender tools/sdsrefine/sdsrefine tools/animate/animate \
         bench/splat_bench bench/plot_csv; do
  [ -x "$BUILD/$t" ] || die "$BUILD/$t is not built (make build)"
done
[ -x /usr/bin/time ] || die "/usr/bin/time is missing (Debian package 'time'): Table 5 reads its peak RSS"
if [ -n "${REPRODUCE_CORPUS:-}" ]; then
  [ -f "$REPRODUCE_CORPUS" ] || die "REPRODUCE_CORPUS=$REPRODUCE_CORPUS: no such file"
fi
if [ -n "${REPRODUCE_MODELS:-}" ]; then
  [ -f "$REPRODUCE_MODELS/config.json" ] || die "REPRODUCE_MODELS=$REPRODUCE_MODELS: no config.json there"
fi
for v in GUIDANCE_URL CLIP_URL; do
  u=${!v:-}
  if [ -n "$u" ] && [[ ! "$u" =~ ^https?://[^/]+ ]]; then
    die "$v=$u: not an http:// or https:// URL"
  fi
done

PY=python3
[ -x "$ROOT/.venv/bin/python" ] && PY="$ROOT/.venv/bin/python"
"$PY" -c "import numpy" 2>/dev/null || die "$PY has no numpy (make deps)"
export GH_DATA_DIR=${GH_DATA_DIR:-$ROOT/data}
mkdir -p "$OUTDIR" || die "$OUTDIR: cannot create"
exec "$PY" "$ROOT/scripts/reproduce/reproduce.py" "$BUILD" "$OUTDIR"
