#!/usr/bin/env bash
# make demo: text → posed, refined, animated 3D Gaussian humans, on the CPU, no model server needed.
#
#   scripts/demo.sh [BUILD] [OUT]        (make demo: build, out/demo)
#
# For each prompt it runs the real pipeline, one tool per stage, the same commands the README shows:
#   partparse | motiongen | fuse → pose.npz;  smpl2gs → human.ply;  sdsrefine → refined.ply;
#   gsrender → turntable strip;  [mesh2gs → the held object];  animate → frames, clip.mp4, seq.npz;
# then evalfid over all prompts' samples, and writes OUT/{index.html, metrics.json, pipeline.sh}.
#
# Environment (all optional):
#   GUIDANCE_URL   refine with the model server at this URL (sdsrefine --guide remote, docs/server.md) instead
#                  of the palette guidance; CLIP scores (evalfid clip) then come from the same server
#   DEMO_QUICK=1   one prompt (the knight with a sword), few iterations, small renders: the CTest run
#   DEMO_PROMPTS   a file with one prompt per line instead of the five built-in ones
#   DEMO_ITERS, DEMO_COUNT, DEMO_SAMPLES, DEMO_SIZE, DEMO_SEED: refinement iterations, Gaussians per human,
#                  pose samples per prompt, render size, seed
set -euo pipefail
BUILD=$(cd "${1:-build}" && pwd)
OUT=${2:-out/demo}
mkdir -p "$(dirname "$OUT")"
OUT="$(cd "$(dirname "$OUT")" && pwd)/$(basename "$OUT")"
ROOT=$(cd "$(dirname "$0")/.." && pwd)
PY="$ROOT/.venv/bin/python"
export GH_DATA_DIR="$ROOT/data"
T="$BUILD/tools"

die() {
    echo "demo: $*" >&2
    exit 1
}
[[ -x "$PY" ]] || die "$PY is missing: run \`make deps\`"
for tool in partparse/partparse motiongen/motiongen fuse/fuse smpl2gs/smpl2gs sdsrefine/sdsrefine \
    gsrender/gsrender animate/animate evalfid/evalfid mesh2gs/mesh2gs; do
    [[ -x "$T/$tool" ]] || die "$T/$tool is missing: build first (make)"
done

if [[ "${DEMO_QUICK:-0}" == 1 ]]; then
    ITERS=${DEMO_ITERS:-40} COUNT=${DEMO_COUNT:-8000} SAMPLES=${DEMO_SAMPLES:-4} SIZE=${DEMO_SIZE:-128}
    FPS=12 REAL=500
else
    ITERS=${DEMO_ITERS:-200} COUNT=${DEMO_COUNT:-30000} SAMPLES=${DEMO_SAMPLES:-8} SIZE=${DEMO_SIZE:-256}
    FPS=24 REAL=2000
fi
SEED=${DEMO_SEED:-0}
[[ "$ITERS$COUNT$SAMPLES$SIZE$SEED" =~ ^[0-9]+$ ]] || die "DEMO_ITERS, DEMO_COUNT, DEMO_SAMPLES, DEMO_SIZE and DEMO_SEED must be whole numbers"
((SIZE % 2 == 0)) || die "DEMO_SIZE must be even (H.264 video)"

PROMPTS=()
if [[ -n "${DEMO_PROMPTS:-}" ]]; then
    [[ -r "$DEMO_PROMPTS" ]] || die "DEMO_PROMPTS: cannot read $DEMO_PROMPTS"
    while IFS= read -r line; do
        [[ -z "${line// /}" || "$line" == \#* ]] || PROMPTS+=("$line")
    done <"$DEMO_PROMPTS"
    ((${#PROMPTS[@]})) || die "DEMO_PROMPTS: $DEMO_PROMPTS holds no prompt"
elif [[ "${DEMO_QUICK:-0}" == 1 ]]; then
    PROMPTS=("a knight in red armour raises a sword with the right hand")
else
    PROMPTS=("a person raises both arms"
        "a person kicks with the left leg"
        "a person bends over and spreads the arms"
        "a person walks forward and swings the arms"
        "a knight in red armour raises a sword with the right hand")
fi

if [[ -n "${GUIDANCE_URL:-}" ]]; then
    GUIDE=(--guide remote --server "$GUIDANCE_URL")
    GUIDE_NAME="remote model server ($GUIDANCE_URL)"
else
    GUIDE=(--guide palette)
    GUIDE_NAME="palette (colour words; no model)"
fi

# OUT is replaced as a whole at the end: never a folder that holds something other than a demo.
if [[ -e "$OUT" && ! -f "$OUT/pipeline.sh" && -n "$(ls -A "$OUT" 2>/dev/null)" ]]; then
    die "$OUT exists and is not a demo folder (no pipeline.sh): give another output folder"
fi

# Everything is built in a staging folder next to OUT and moved into place at the end: a failed run leaves
# the previous demo as it was.
mkdir -p "$(dirname "$OUT")"
STAGE=$(mktemp -d "$(dirname "$OUT")/.demo.XXXXXX")
STAGE=$(cd "$STAGE" && pwd)
trap 'rm -rf "$STAGE"' EXIT
# Every tool runs inside the demo folder (each prompt's in its own), with relative file names: the PLYs'
# `pose` comments then name the pose.npz beside them, wherever the folder is moved.
cd "$STAGE"
START=$(date +%s%N)
PIPELINE="$STAGE/pipeline.sh"
{
    echo "#!/usr/bin/env bash"
    echo "# The commands \`make demo\` ran ($(date -u +%Y-%m-%dT%H:%MZ)), with the tools on PATH:"
    echo "#   export PATH=\"$T/partparse:$T/motiongen:$T/fuse:$T/smpl2gs:$T/sdsrefine:$T/gsrender:$T/animate:$T/evalfid:$T/mesh2gs:\$PATH\""
    echo "# Run it from this folder to redo the demo in place."
    echo "set -euo pipefail"
    echo 'cd "$(dirname "$0")"'
} >"$PIPELINE"

# Commands go into pipeline.sh as a user would type them: tool names without the build path, file names
# relative to the demo folder, words quoted only where the shell needs it.
shown() {
    local a out=()
    for a in "$@"; do
        a=${a//$T\/*\//}
        a=${a#$STAGE/}
        if [[ "$a" =~ ^[A-Za-z0-9_./,:=+@%-]+$ ]]; then out+=("$a"); else out+=("'${a//\'/\'\\\'\'}'"); fi
    done
    echo "${out[*]}"
}
STAGE_TIMES="$STAGE/stage_times.tsv"
: >"$STAGE_TIMES"
# run NAME CMD…: logs the command into pipeline.sh, runs it, times it (stage_times.tsv, milliseconds).
run() {
    local name=$1 t0
    shift
    shown "$@" >>"$PIPELINE"
    t0=$(date +%s%N)
    "$@"
    echo -e "$name\t$((($(date +%s%N) - t0) / 1000000))" >>"$STAGE_TIMES"
}
# also CMD…: logs it into pipeline.sh and runs it (the untimed glue: folders, the strip, the pose batch).
also() {
    shown "$@" >>"$PIPELINE"
    "$@"
}
# pipe NAME CMD… -- CMD… -- …: one shell pipeline, logged as `a | b | c`.
pipe() {
    local name=$1 t0 line="" cmds=() cur=()
    shift
    for a in "$@" --; do
        if [[ "$a" == -- ]]; then
            line+="${line:+ | }$(shown "${cur[@]}")"
            cmds+=("$(printf '%q ' "${cur[@]}")")
            cur=()
        else
            cur+=("$a")
        fi
    done
    echo "$line" >>"$PIPELINE"
    t0=$(date +%s%N)
    local joined
    joined=$(printf '%s| ' "${cmds[@]}")
    bash -o pipefail -c "${joined%| }"
    echo -e "$name\t$((($(date +%s%N) - t0) / 1000000))" >>"$STAGE_TIMES"
}

n=${#PROMPTS[@]}
echo "demo: $n prompt(s) → $OUT (guidance: $GUIDE_NAME; $ITERS iterations, $COUNT Gaussians, ${SIZE}² renders)" >&2
echo "demo: the reference poses for FID: the embedded corpus's test split ($REAL samples)" >&2
echo "# the FID reference: the embedded corpus's test split" >>"$PIPELINE"
run corpus "$T/motiongen/motiongen" corpus --synthetic --count "$REAL" --split test --seed 1 \
    -o corpus_test.npz -q

MANIFEST="$STAGE/manifest.tsv"
: >"$MANIFEST"
declare -A OBJECT_PLY=()
for i in "${!PROMPTS[@]}"; do
    prompt=${PROMPTS[$i]}
    # 01-raises-both-arms: the number, then up to six words of the prompt without its subject
    words=$(echo "$prompt" | tr 'A-Z' 'a-z' | sed -E 's/^(a person|someone|the person) //' | tr -cs 'a-z0-9' ' ')
    slug=$(printf '%02d-%s' $((i + 1)) "$(echo $words | cut -d' ' -f1-6 | tr ' ' '-')")
    echo -e "\n# [$((i + 1))/$n] $prompt" >>"$PIPELINE"
    also mkdir -p "$slug"
    also cd "$slug"
    echo "demo: [$((i + 1))/$n] \"$prompt\"" >&2
    echo "demo:   text → part texts → part latents → pose (partparse | motiongen | fuse)" >&2
    pipe "$slug/text_to_pose" "$T/partparse/partparse" "$prompt" -o - -q -- \
        "$T/motiongen/motiongen" - --samples "$SAMPLES" --seed $((SEED + i)) -o - -q -- \
        "$T/fuse/fuse" - --seed $((SEED + i)) -o "pose.npz" -q
    # The held object and the hand, as partparse found them ("… raises a sword with the right hand").
    IFS=$'\t' read -r object contact < <("$PY" -c 'import sys, numpy as np; d = np.load(sys.argv[1]);
g = lambda k: str(d[k]) if k in d.files else ""; print(g("object") + "\t" + g("contact_part").replace(" ", "_"))' pose.npz)
    echo "demo:   pose → $COUNT surface Gaussians bound to the body (smpl2gs)" >&2
    run "$slug/smpl2gs" "$T/smpl2gs/smpl2gs" "pose.npz" --index 0 --mode surface --count "$COUNT" \
        --seed "$SEED" -o "human.ply" --mesh-out "body.ply" -q
    echo "demo:   refine the appearance, $ITERS iterations (sdsrefine, $GUIDE_NAME)" >&2
    run "$slug/sdsrefine" "$T/sdsrefine/sdsrefine" "human.ply" --parts "pose.npz" "${GUIDE[@]}" \
        --iters "$ITERS" --size "$SIZE" --seed "$SEED" -o "refined.ply"
    echo "demo:   turntable views (gsrender)" >&2
    run "$slug/gsrender" "$T/gsrender/gsrender" "refined.ply" -o "views" --orbit 8 --elevation 10 \
        --radius 3.0 --size "$SIZE" --bg 1,1,1 --no-exr -q
    also "$PY" "$ROOT/scripts/png_grid.py" "turntable.png" 8 views/000[0-7].png
    held=()
    if [[ -n "$object" ]]; then
        mesh="$ROOT/data/objects/$object.ply"
        if [[ -r "$mesh" ]]; then
            if [[ -z "${OBJECT_PLY[$object]:-}" ]]; then
                echo "demo:   the held object: data/objects/$object.ply → Gaussians (mesh2gs)" >&2
                also mkdir -p ../objects
                run "objects/$object" "$T/mesh2gs/mesh2gs" "$mesh" -o "../objects/$object.ply" --seed "$SEED" -q
                OBJECT_PLY[$object]="../objects/$object.ply"
            fi
            mapfile -t flags < <("$PY" "$ROOT/scripts/demo_report.py" --object-flags "$ROOT/data/objects/objects.json" \
                "$object" "$contact")
            held=(--object "${OBJECT_PLY[$object]}" --parts "pose.npz" "${flags[@]}")
        else
            echo "demo:   (no mesh for the object \"$object\" in data/objects/: animated without it)" >&2
        fi
    fi
    echo "demo:   animate: relaxed → the pose → relaxed${held:+, holding the $object} (animate)" >&2
    run "$slug/animate" "$T/animate/animate" "refined.ply" -o "frames" --pose "pose.npz" --index 0 \
        "${held[@]}" --size "$SIZE" --fps "$FPS" --orbit 60 --azimuth -30 --elevation 10 --radius 3.2 --bg 1,1,1 \
        --video "clip.mp4" --export-npz "seq.npz" -q
    if [[ -n "${GUIDANCE_URL:-}" ]]; then
        run "$slug/clip" "$T/evalfid/evalfid" clip --clip-server "$GUIDANCE_URL" --ply "refined.ply" \
            --prompt "$prompt" -o "clip.json" -q
    fi
    if [[ ${#held[@]} -gt 0 ]]; then
        run "$slug/penetration" "$T/evalfid/evalfid" penetration "frames/penetration.json" \
            -o "penetration.json" -q
    fi
    also cd ..
    echo -e "$slug\t$prompt" >>"$MANIFEST"
done

echo "demo: metrics over all prompts' samples vs the corpus test split (evalfid)" >&2
echo -e "\n# all prompts' samples against the corpus" >>"$PIPELINE"
poses=()
while IFS=$'\t' read -r slug _; do poses+=("$slug/pose.npz"); done <"$MANIFEST"
also "$PY" "$ROOT/scripts/demo_report.py" --concat-poses generated_poses.npz "${poses[@]}"
# evalfid's warnings (fewer samples than dimensions: the regularised FID) go to evalfid.log; the page says so.
if ! run metrics "$T/evalfid/evalfid" --real corpus_test.npz --gen generated_poses.npz --parts -o evalfid.json \
    --plot part_fid.png -q 2>evalfid.log; then
    cat evalfid.log >&2
    exit 1
fi

TOTAL_MS=$((($(date +%s%N) - START) / 1000000))
"$PY" "$ROOT/scripts/demo_report.py" "$STAGE" --guide "$GUIDE_NAME" --iters "$ITERS" --count "$COUNT" \
    --samples "$SAMPLES" --size "$SIZE" --seed "$SEED" --total-ms "$TOTAL_MS"
rm -f "$MANIFEST"
chmod +x "$PIPELINE"
rm -rf "$OUT"
mv "$STAGE" "$OUT"
trap - EXIT
echo "demo: done in $((TOTAL_MS / 1000)) s: open $OUT/index.html (PLYs, turntables, videos, metrics.json, pipeline.sh)" >&2
