#!/usr/bin/env python3
"""`make reproduce`: our analogues of the seed papers' tables, regenerated from scratch by running the project's
binaries, into OUTDIR/report.md (+ PNG plots, CSVs, the metrics files). scripts/reproduce.sh checks the
environment and calls this; docs/reproduce.md describes the tables, the modes and the variables.

    reproduce.py BUILD OUTDIR

Environment: REPRODUCE_QUICK=1 (the reduced mode the test runs), REPRODUCE_CORPUS (a corpus.npz: its test split
is "real"), REPRODUCE_MODELS (motiongen/fuse weights), GUIDANCE_URL (+ GUIDANCE_MODEL, GUIDANCE_PROMPT: a model
server for sdsrefine --guide remote), CLIP_URL (+ CLIP_MODEL: evalfid clip --clip-server).
"""
import json
import os
import re
import shutil
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from common import (Failure, Runner, box_ply, fmt, load_json, machine, progress, table,  # noqa: E402
                    write_csv)

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PARTS = ["head", "left_arm", "right_arm", "torso", "left_leg", "right_leg"]
QUICK = os.environ.get("REPRODUCE_QUICK", "") not in ("", "0")

# Sizes per mode. Quick: the test's mode (≤ 2–3 min on 2 loaded cores); full: ≤ ~30 min there.
CFG = {
    "prompts": 200 if QUICK else 1000,          # test-split prompts generated (Tables 2, 3)
    "refs": 600 if QUICK else 4000,             # synthetic test split rows (the first `prompts` are the prompts)
    "mm_texts": 10 if QUICK else 50,            # multimodality: texts × samples
    "mm_samples": 5 if QUICK else 10,
    "counts": [2048, 10000, 50000] if QUICK else [2048, 4096, 6890, 10000, 50000, 100000, 200000],
    "views": 12 if QUICK else 60,               # gsrender orbit views timed per count
    "sds_iters": 300 if QUICK else 4000,
    "sds_size": 64 if QUICK else 128,
    "sds_free_iters": 0 if QUICK else 2000,     # analytic with --free-positions (focal depth, densify)
    "anim_gaussians": 20000 if QUICK else 100000,
    "anim_size": 96 if QUICK else 256,
    "anim_fps": 5 if QUICK else 10,
    "anim_cases": 2 if QUICK else 4,
}
SEED_TABLE5 = "2048 / 4096 / 6890 / 10000 Gaussians → 120 / 78 / 45 / 22 FPS (RTX 4090)"


def png_link(out, path, alt):
    return "![%s](%s)" % (alt, os.path.relpath(path, out))


def plot(R, csv, png, x, y, title, xlabel, ylabel, group=None, log_y=False):
    cmd = [R.tool("plot_csv"), csv, png, "--x", x, "--y", y, "--title", title, "--x-label", xlabel,
           "--y-label", ylabel] + (["--group", group] if group else []) + (["--log-y"] if log_y else [])
    R.run(cmd)
    return png


# ---------------------------------------------------------------------------------------------------- Tables 2, 3
def stage_motion(R, out):
    models = os.environ.get("REPRODUCE_MODELS", "")
    margs = ["--models", models] if models else []
    corpus = os.environ.get("REPRODUCE_CORPUS", "")
    ids = {}
    test = R.w("test_split.npz")
    if corpus:
        c = dict(np.load(corpus))
        for key in ("text", "poses"):
            if key not in c:
                raise Failure("REPRODUCE_CORPUS=%s: no key '%s' (expected motiongen corpus output)" % (corpus, key))
        rows = np.nonzero(c["split"] == "test")[0] if "split" in c else np.arange(len(c["text"]))
        if len(rows) < 150:
            raise Failure("REPRODUCE_CORPUS=%s: %d test rows, need at least 150" % (corpus, len(rows)))
        np.savez(test, text=c["text"][rows], poses=c["poses"][rows].astype(np.float32))
        source = "`%s` (its `split == test` rows: %d)" % (corpus, len(rows))
    else:
        _, ids["corpus"] = R.run([R.tool("motiongen"), "corpus", "--synthetic", "--count", CFG["refs"], "--split",
                                  "test", "--seed", 1, "-o", test, "-q"])
        source = "the embedded synthetic corpus's test split (`motiongen corpus --synthetic --split test`, %d rows)" \
            % CFG["refs"]
    c = np.load(test)
    n = len(c["text"])
    m = min(CFG["prompts"], n // 2)
    # Prompts = the first m test rows; "real" = the other test rows (disjoint from the prompts' own poses).
    np.savez(R.w("real.npz"), poses=c["poses"][m:])
    np.savez(R.w("gt.npz"), poses=c["poses"][:m])
    with open(R.w("prompts.txt"), "w") as f:
        f.write("\n".join(str(t).replace("\n", " ") for t in c["text"][:m]) + "\n")
    k, s = CFG["mm_texts"], CFG["mm_samples"]
    with open(R.w("mm_prompts.txt"), "w") as f:
        f.write("\n".join(str(t).replace("\n", " ") for t in c["text"][:k]) + "\n")
    _, ids["parse"] = R.run([R.tool("partparse"), "--text-file", R.w("prompts.txt"), "--batch", "-o",
                             R.w("parts.npz")])
    _, ids["parse_mm"] = R.run([R.tool("partparse"), "--text-file", R.w("mm_prompts.txt"), "--batch", "-o",
                                R.w("mm_parts.npz")])
    variants = [("full model (local generation + fusion)", "full", [], []),
                ("`--global-text` (no local generation)", "global_text", ["--global-text"], []),
                ("`--no-fusion` (part decoders, no fusion)", "no_fusion", [], ["--no-fusion"])]
    rows = []

    def evaluate(tag, gen, mm=None):
        ev_ids = []
        _, i = R.run([R.tool("evalfid"), "--real", R.w("real.npz"), "--gen", gen, "--key", "poses", "--parts",
                      "-o", R.w(tag + "_metrics.json"), "--plot", os.path.join(out, "part_fid_%s.png" % tag), "-q"])
        ev_ids.append(i)
        met = load_json(R.w(tag + "_metrics.json"))
        mmv = None
        if mm:
            _, i = R.run([R.tool("evalfid"), "--real", R.w("real.npz"), "--gen", mm, "--key", "poses", "-o",
                          R.w(tag + "_mm.json"), "-q"])
            ev_ids.append(i)
            mmv = load_json(R.w(tag + "_mm.json")).get("multimodality")
        return met, mmv, ev_ids

    for label, tag, gen_flags, fuse_flags in variants:
        progress("  motion: %s" % tag)
        lat, pose = R.w(tag + "_latents.npz"), R.w(tag + "_pose.npz")
        _, i1 = R.run([R.tool("motiongen"), R.w("parts.npz"), "-o", lat, "--samples", 1, "--seed", 0, "-q"]
                      + gen_flags + margs)
        _, i2 = R.run([R.tool("fuse"), lat, "-o", pose, "-q"] + fuse_flags + margs)
        mlat, mpose = R.w(tag + "_mm_latents.npz"), R.w(tag + "_mm_pose.npz")
        _, i3 = R.run([R.tool("motiongen"), R.w("mm_parts.npz"), "-o", mlat, "--samples", s, "--seed", 0, "-q"]
                      + gen_flags + margs)
        _, i4 = R.run([R.tool("fuse"), mlat, "-o", mpose, "-q"] + fuse_flags + margs)
        # motiongen writes a prompt's samples together (prompt-major): text_ids groups them for evalfid.
        p = np.load(mpose)["poses"]
        np.savez(R.w(tag + "_mm_ids.npz"), poses=p, text_ids=np.repeat(np.arange(k), s).astype(np.int64))
        met, mmv, ev = evaluate(tag, pose, R.w(tag + "_mm_ids.npz"))
        rows.append((label, tag, met, mmv, [ids["parse"], i1, i2, ids["parse_mm"], i3, i4] + ev))
    met, _, ev = evaluate("ground_truth", R.w("gt.npz"))
    rows.insert(0, ("ground truth (the prompts' own test poses)", "ground_truth", met, None, ev))

    t2 = [(label, fmt(met["fid"]), fmt(met.get("diversity")), fmt(mmv) if mmv is not None else "–", R.cite(cids))
          for label, _, met, mmv, cids in rows]
    t3 = [[label] + [fmt(met["part_fid"][p]) for p in PARTS] + [R.cite(cids[-2] if len(cids) > 1 else cids[-1])]
          for label, _, met, _, cids in rows]
    csv_rows = [[tag, met["fid"], met.get("diversity"), mmv] + [met["part_fid"][p] for p in PARTS]
                for _, tag, met, mmv, _ in rows]
    write_csv(os.path.join(out, "motion_fid.csv"), ["variant", "fid", "diversity", "multimodality"] + PARTS,
              csv_rows)
    # One picture of the ablations side by side: Part-FID per part index, one line per variant (log scale).
    long_csv = os.path.join(out, "part_fid_by_variant.csv")
    write_csv(long_csv, ["part", "variant", "part_fid"],
              [[j, tag, met["part_fid"][p]] for _, tag, met, _, _ in rows for j, p in enumerate(PARTS)])
    compare = plot(R, long_csv, os.path.join(out, "part_fid_by_variant.png"), "part", "part_fid",
                   "Part-FID by variant", "part (0 head ... 5 r-leg)", "Part-FID", group="variant",
                   log_y=True)
    real_div = rows[0][2].get("diversity_real")
    md = ["## Seed 000 Table 2 — FID of generated poses vs real",
          "Real = %s minus the %d prompt rows (%d poses); each variant generates one pose per prompt (partparse "
          "rule texts → motiongen, 50 DDIM steps, guidance 2.5, seed 0 → fuse). Features: evalfid's built-in "
          "root-relative joint positions (24 × 3, zero betas). Multimodality: %d texts × %d samples. Diversity of "
          "the real set: %s. Models: %s. The script's own step between the commands: numpy row slices of the "
          "test split (`$WORK/real.npz`, `$WORK/gt.npz`) and `text_ids` added to the multimodality poses."
          % (source, m, n - m, k, s, fmt(real_div), "`%s`" % models if models else "the shipped `data/models`"),
          "", table(["variant", "FID ↓", "diversity", "multimodality", "commands"], t2), "",
          "The seed's anchors (static poses, TMR-latent FID, HumanML3D; not comparable with our joint-position "
          "FID): ours 0.429, MotionDiffuse 0.687, MDM 0.747, MLD 1.753.", "",
          "## Seed 000 Table 3 — Part-FID with and without local generation / fusion",
          "`evalfid --parts`: the FID of each part's joint columns (head {12, 15}, left arm {13, 16, 18, 20, 22}, "
          "right arm {14, 17, 19, 21, 23}, torso {0, 3, 6, 9}, legs {1, 4, 7, 10} / {2, 5, 8, 11}), on the "
          "poses of Table 2 (its rows cite the commands that generated them; here the evalfid run).", "",
          table(["variant"] + PARTS + ["command"], t3), "",
          "The seed's Part-FID (KIT-ML, ours / MDM): head 1.32 / 1.63, l-arm 1.20 / 1.57, r-arm 1.24 / 1.59, "
          "torso 1.58 / 2.41, l-leg 1.09 / 1.75, r-leg 1.15 / 1.80.", ""]
    md += ["Side by side (log scale; parts in the order of the table, 0 = head … 5 = right leg), then each variant:",
           "", png_link(out, compare, "Part-FID by variant"), ""]
    md += [" ".join(png_link(out, os.path.join(out, "part_fid_%s.png" % tag), "Part-FID " + tag)
                    for _, tag, _, _, _ in rows), ""]
    return md, {"fid": {tag: met["fid"] for _, tag, met, _, _ in rows}}


# ---------------------------------------------------------------------------------------------------- Table 5
def stage_splats(R, out):
    rows, csv = [], []
    for count in CFG["counts"]:
        progress("  splats: %d Gaussians" % count)
        ply = R.w("splats_%d.ply" % count)
        _, i1 = R.run([R.tool("smpl2gs"), "-o", ply, "--mode", "surface", "--count", count, "--color", "random",
                       "--seed", 0, "-q"])
        cmd = ["/usr/bin/time", "-v", R.tool("gsrender"), ply, "-o", R.w("views_%d" % count), "--orbit",
               CFG["views"], "--elevation", 15, "--radius", 3, "--fov", 40, "--size", 512, "--no-png", "--no-exr", "-v"]
        # Three runs (the machine is shared): the median views/s, the largest peak RSS.
        fpss, rsss, walls, i2 = [], [], [], []
        for _ in range(3):
            r, cid = R.run(cmd)
            i2.append(cid)
            fps = re.findall(r"([0-9.]+) views/s", r.stderr)
            rss = re.search(r"Maximum resident set size \(kbytes\): (\d+)", r.stderr)
            wall = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): ([0-9:.]+)", r.stderr)
            if not fps or not rss or not wall:
                raise Failure("splats: gsrender -v / time -v printed no views/s or peak RSS")
            fpss.append(float(fps[-1]))
            rsss.append(int(rss.group(1)) / 1024)
            walls.append(wall.group(1))
        fps, rss_mb = float(np.median(fpss)), max(rsss)
        ply_mb = os.path.getsize(ply) / 2**20
        rows.append([count, fmt(fps, 3), "%s–%s" % (fmt(min(fpss), 3), fmt(max(fpss), 3)), fmt(1000 / fps, 3),
                     fmt(rss_mb, 3), fmt(ply_mb, 3), " / ".join(walls), R.cite([i1] + i2)])
        csv.append([count, fps, 1000 / fps, rss_mb, ply_mb])
        os.remove(ply)
    path = os.path.join(out, "splat_count.csv")
    write_csv(path, ["gaussians", "fps", "ms_per_view", "peak_rss_mb", "ply_mb"], csv)
    p1 = plot(R, path, os.path.join(out, "splat_count_fps.png"), "gaussians", "fps",
              "Render FPS vs Gaussian count (512x512, CPU)", "Gaussians", "FPS", log_y=True)
    p2 = plot(R, path, os.path.join(out, "splat_count_rss.png"), "gaussians", "peak_rss_mb",
              "gsrender peak RSS vs Gaussian count", "Gaussians", "MB")
    md = ["## Seed 000 Table 5 — Gaussian count vs render FPS and memory (our CPU kernels)",
          "`smpl2gs --mode surface --count N --color random` (the default body), then `gsrender` over %d orbit "
          "views at 512² (elevation 15°, radius 3 m, FOV 40°, no image files written) under `/usr/bin/time -v`, "
          "three "
          "runs per count. "
          "FPS = gsrender's own views/s over the render loop (all cores); peak RSS = the whole gsrender process "
          "(binary, PLY, buffers). Seed 000 Table 5: %s." % (CFG["views"], SEED_TABLE5), "",
          table(["Gaussians", "FPS (median of 3)", "FPS range", "ms / view", "peak RSS (MB)", "PLY (MB)",
                 "gsrender wall (3 runs)", "commands"], rows),
          "", png_link(out, p1, "FPS vs count") + " " + png_link(out, p2, "RSS vs count"), ""]
    return md, {}


# ---------------------------------------------------------------------------------------------------- Table 6
ITER_RE = re.compile(r"iteration (\d+): loss (\S+)(?: psnr_mode (\S+))?(?: mse (\S+))?")
WROTE_RE = re.compile(r"wrote (\d+) Gaussians to .*?(?:\(PSNR ([0-9.]+) dB\))?; ([0-9.]+) s \(render\+backward\+Adam "
                      r"([0-9.]+) s, guidance ([0-9.]+) s\)")


def refine_run(R, name, args):
    """One sdsrefine run with -v; returns its per-100-iteration trace (iteration, seconds, loss, psnr, mse), the
    final line's numbers, and the command id."""
    trace = []

    def on_line(line, t):
        m = ITER_RE.search(line)
        if m:
            trace.append((int(m.group(1)), t, float(m.group(2)), float(m.group(3)) if m.group(3) else None,
                          float(m.group(4)) if m.group(4) else None))

    r, cid = R.run([R.tool("sdsrefine")] + args + ["-v"], stream=on_line)
    m = WROTE_RE.search(r.stderr)
    if not m:
        raise Failure("refine: sdsrefine %s printed no final 'wrote …' line" % name)
    final = {"gaussians": int(m.group(1)), "iterations": int(args[args.index("--iters") + 1]),
             "psnr": float(m.group(2)) if m.group(2) else None,
             "seconds": float(m.group(3)), "render_backward_adam_s": float(m.group(4)),
             "guidance_s": float(m.group(5))}
    return trace, final, cid


def stage_refine(R, out):
    it, size = CFG["sds_iters"], CFG["sds_size"]
    _, i1 = R.run([R.tool("smpl2gs"), "-q", "-o", R.w("refine_init.ply"), "--mode", "surface", "--count", 6890,
                   "--color", "random", "--seed", 1])
    _, i2 = R.run([R.tool("smpl2gs"), "-q", "-o", R.w("refine_mode.ply"), "--mode", "surface", "--count", 6890,
                   "--color", "parts", "--seed", 1])
    palette_prompt = "a man in a red shirt and blue jeans"
    runs = [("analytic", "analytic, positions fixed", ["--prompt", "a person", "--guide", "analytic", "--reference",
                                                        R.w("refine_mode.ply")], it),
            ("palette", "palette (\"%s\")" % palette_prompt, ["--prompt", palette_prompt, "--guide", "palette"], it)]
    if CFG["sds_free_iters"]:
        runs.append(("analytic_free", "analytic, `--free-positions` (focal depth + densify)",
                     ["--prompt", "a person", "--guide", "analytic", "--reference", R.w("refine_mode.ply"),
                      "--free-positions"], CFG["sds_free_iters"]))
    if os.environ.get("GUIDANCE_URL"):
        gp = os.environ.get("GUIDANCE_PROMPT", "a knight in red armour")
        runs.append(("remote", "remote (`%s`, \"%s\")" % (os.environ["GUIDANCE_URL"], gp),
                     ["--prompt", gp, "--guide", "remote", "--server", os.environ["GUIDANCE_URL"], "--model",
                      os.environ.get("GUIDANCE_MODEL", "sds")], it))
    results = {}
    for name, label, args, iters in runs:
        progress("  refine: %s, %d iterations at %d²" % (name, iters, size))
        results[name] = (label,) + refine_run(R, name, [R.w("refine_init.ply"), "-o", R.w("refined_%s.ply" % name),
                                                        "--iters", iters, "--size", size, "--seed", 0] + args)
    # Checkpoints: a handful of the logged iterations (every 100).
    marks = sorted({x for x in (100, 200, 300, 500, 1000, 2000, 3000, 4000) if x <= it} | {it})
    def quality(psnr, mse):
        # analytic: PSNR vs the mode; palette: its MSE to the target; remote: only the loss column.
        return ("PSNR %s dB" % fmt(psnr)) if psnr is not None else ("MSE %s" % fmt(mse)) if mse is not None else "–"

    rows, csv = [], []
    for name, (label, trace, final, cid) in results.items():
        for (k, t, loss, psnr, mse) in trace:
            csv.append([name, k, t, loss, psnr, mse])
        for k, t, loss, psnr, mse in trace:
            if k in marks:
                rows.append([label, k, quality(psnr, mse), fmt(loss), fmt(t, 3), R.cite(cid)])
        last = trace[-1] if trace else (None, None, None, None, None)
        rows.append([label + ", **final**", final["iterations"],
                     ("PSNR %s dB (8 turntable views)" % fmt(final["psnr"])) if final["psnr"] is not None else
                     quality(last[3], last[4]), fmt(last[2]) if last[2] is not None else "–",
                     "%s (render+bwd+Adam %s, guidance %s)" % (fmt(final["seconds"], 3),
                                                               fmt(final["render_backward_adam_s"], 3),
                                                               fmt(final["guidance_s"], 3)), R.cite(cid)])
    path = os.path.join(out, "refine_convergence.csv")
    write_csv(path, ["run", "iteration", "seconds", "loss", "psnr_mode_db", "mse"], csv)
    pngs = [plot(R, path, os.path.join(out, "refine_psnr.png"), "iteration", "psnr_mode_db",
                 "analytic guidance: PSNR vs the mode", "iteration", "dB", group="run")]
    if any(r[5] for r in csv):
        pngs.append(plot(R, path, os.path.join(out, "refine_palette_mse.png"), "iteration", "mse",
                         "palette guidance: MSE to the palette target", "iteration", "MSE", group="run", log_y=True))
    md = ["## Seed 000 Table 6 — refinement iterations vs quality and time",
          "Start: 6,890 surface Gaussians with random colours (`smpl2gs --color random --seed 1` %s); the analytic "
          "prior's mode: the same samples in part colours (%s). `sdsrefine -v --iters N --size %d` (4 hybrid views "
          "per iteration, SDS weighting, guidance scale 100), one run per guidance; its log every 100 iterations "
          "gives the checkpoints, the seconds are wall time since the run started (read as the log lines "
          "arrive). Quality: analytic — `psnr_mode`, PSNR of the iteration's views against the mode's renders; "
          "the final row is sdsrefine's PSNR over 8 turntable views. Palette — the loss, the mean squared "
          "difference to the palette target (docs/sdsrefine.md: a deterministic colouring, not a diffusion "
          "prior). The seed runs 4000 iterations of Flux SDS; its table is not on the same scale."
          % (R.cite(i1), R.cite(i2), size), "",
          table(["guidance", "iteration", "quality", "loss", "seconds", "command"], rows), "",
          " ".join(png_link(out, p, os.path.basename(p)) for p in pngs), ""]
    return md, {"refined": {n: R.w("refined_%s.ply" % n) for n in results}, "palette_prompt": palette_prompt}


# ---------------------------------------------------------------------------------------------------- AvatarGO
def stage_avatargo(R, out):
    human = R.w("anim_human.ply")
    _, i0 = R.run([R.tool("smpl2gs"), "--mode", "surface", "--count", CFG["anim_gaussians"], "--color", "parts",
                   "--opacity", 0.6, "-o", human, "-q"])
    box = R.w("box.ply")
    nbox = box_ply(box)
    # docs/tools/animate.md's example pose: right arm up and forward, elbow bent, left arm lowered, left leg lifted.
    p = np.zeros((1, 72), np.float32)
    p[0, 17 * 3:18 * 3] = (0, -0.9, 0.3)
    p[0, 19 * 3:20 * 3] = (0, 1.2, 0)
    p[0, 16 * 3:17 * 3] = (0, 0, -1.2)
    p[0, 1 * 3:2 * 3] = (-0.9, 0, 0)
    p[0, 4 * 3:5 * 3] = (1.2, 0, 0)
    np.savez(R.w("pose_example.npz"), poses=p, betas=np.zeros((1, 10), np.float32), trans=np.zeros((1, 3), np.float32))
    np.savez(R.w("pose_tpose.npz"), poses=np.zeros((1, 72), np.float32))
    cases = [("right arm raised, box in the right hand (docs/tools/animate.md's example)", "example",
              R.w("pose_example.npz"), ["--contact", "right_hand", "--object-size", 0.2, "--object-offset",
                                        "0,-0.13,0"], [])]
    def from_text(tag, text, extra):
        _, a = R.run([R.tool("partparse"), text, "-o", R.w(tag + "_parts.npz")])
        _, b = R.run([R.tool("motiongen"), R.w(tag + "_parts.npz"), "-o", R.w(tag + "_latents.npz"), "--seed", 0,
                      "-q"])
        _, c = R.run([R.tool("fuse"), R.w(tag + "_latents.npz"), "-o", R.w(tag + "_pose.npz"), "-q"])
        return ("generated from \"%s\" (contact from partparse; the box stands in for any object)" % text, tag,
                R.w(tag + "_pose.npz"),
                ["--parts", R.w(tag + "_parts.npz")] + extra, [a, b, c])

    cases.append(from_text("cup", "a person holds a cup in the left hand and raises the left arm",
                           ["--object-size", 0.12, "--object-offset", "0,-0.06,0"]))
    if CFG["anim_cases"] >= 3:
        cases.append(("relaxed → T-pose → relaxed, box in the right hand", "tpose", R.w("pose_tpose.npz"),
                      ["--contact", "right_hand", "--object-size", 0.25, "--object-offset", "0,-0.15,0"], []))
        cases.append(from_text("both", "a person raises both arms holding a box in both hands",
                               ["--object-size", 0.3]))
    rows, csv = [], []
    for label, tag, pose, extra, pre in cases:
        progress("  avatargo: %s" % tag)
        frames = R.w("frames_" + tag)
        shutil.rmtree(frames, ignore_errors=True)
        _, i1 = R.run([R.tool("animate"), human, "-o", frames, "--pose", pose, "--object", box, "--size",
                       CFG["anim_size"], "--fps", CFG["anim_fps"], "--orbit", 40, "--azimuth", -20, "-q"] + extra)
        shutil.copy(os.path.join(frames, "penetration.json"), R.w("penetration_%s.json" % tag))
        _, i2 = R.run([R.tool("evalfid"), "penetration", R.w("penetration_%s.json" % tag), "-o",
                       R.w("penetration_metrics_%s.json" % tag), "-q"])
        met = load_json(R.w("penetration_metrics_%s.json" % tag))["penetration"]
        pl, op = met["plain"], met["optimised"]
        nframes = len(load_json(R.w("penetration_%s.json" % tag))["frames"])
        rows.append([label, nframes,
                     "%s → %s" % (fmt(100 * pl["inside_fraction"], 3), fmt(100 * op["inside_fraction"], 3)),
                     "%s → %s" % (fmt(1000 * pl["max_depth"], 3), fmt(1000 * op["max_depth"], 3)),
                     "%s → %s" % (fmt(pl["fraction_frames"], 3), fmt(op["fraction_frames"], 3)),
                     "%s → %s" % (fmt(1000 * pl["contact_distance_mean"], 3),
                                  fmt(1000 * op["contact_distance_mean"], 3)),
                     R.cite([i0] + pre + [i1, i2])])
        csv.append([tag, pl["inside_fraction"], op["inside_fraction"], pl["max_depth"], op["max_depth"],
                    pl["contact_distance_mean"], op["contact_distance_mean"]])
        # The middle frame, for the report.
        pngs = sorted(f for f in os.listdir(frames) if re.fullmatch(r"\d+\.png", f))
        if pngs:
            shutil.copy(os.path.join(frames, pngs[len(pngs) // 2]), os.path.join(out, "avatargo_%s.png" % tag))
        shutil.rmtree(frames)
    write_csv(os.path.join(out, "penetration.csv"), ["case", "inside_plain", "inside_optimised", "max_depth_plain_m",
                                                     "max_depth_optimised_m", "contact_mean_plain_m",
                                                     "contact_mean_optimised_m"], csv)
    worse = [row[0] for row, c in zip(rows, csv) if c[2] >= c[1] and c[1] > 0]
    note = ""
    if worse:
        note = "Not improved by the optimisation: %s." % "; ".join(worse)
        if any("both hands" in w for w in worse):
            note += (" With \"both hands\" the box is placed at the centroid of both hands' Gaussians in the PLY's "
                     "rest (T-)pose — between the hands at chest height, inside the body — and the per-frame "
                     "correction starts there; reported as measured.")
        note += "\n"
    md = ["## AvatarGO — penetration, plain vs correspondence-aware object motion",
          "A %d-Gaussian surface human (part colours, opacity 0.6) holding a %d-Gaussian box; `animate --pose` "
          "eases from the relaxed pose into the pose and back (%d fps, %d², a 40° orbit). Plain = the object "
          "following the mean of its Gaussians' nearest-vertex transforms (seed 002 Eq. 14); optimised = the "
          "per-frame Ceres correction with the correspondence-aware, non-penetration and smoothness terms "
          "(Eq. 15–16). Numbers from `evalfid penetration` on animate's penetration.json, plain → optimised."
          % (CFG["anim_gaussians"], nbox, CFG["anim_fps"], CFG["anim_size"]), "",
          table(["case", "frames", "centres inside (%, mean over frames)", "max depth (mm)",
                 "fraction of frames with any centre inside", "contact distance, mean (mm)", "commands"], rows), "",
          note, " ".join(png_link(out, os.path.join(out, "avatargo_%s.png" % c[1]), "middle frame " + c[1])
                   for c in cases if os.path.exists(os.path.join(out, "avatargo_%s.png" % c[1]))), ""]
    return md, {}


# ---------------------------------------------------------------------------------------------------- splat_bench
def stage_splat_bench(R, out):
    sys.path.insert(0, os.path.join(REPO, "bench"))
    import collect  # bench/collect.py: benchmark names → record names
    js = R.w("splat_bench.json")
    cmd = [R.tool("splat_bench"), "--benchmark_out=" + js, "--benchmark_out_format=json"]
    if QUICK:
        cmd += ["--benchmark_filter=BM_Splat(Forward|ForwardBackward)/6890/512/0", "--benchmark_min_time=0.05"]
    else:
        cmd += ["--benchmark_repetitions=3", "--benchmark_report_aggregates_only=false"]
    _, cid = R.run(cmd)
    data = load_json(js)
    shutil.copy(js, os.path.join(out, "splat_bench.json"))
    runs = {}
    for b in data["benchmarks"]:
        if b.get("run_type") != "iteration":
            continue
        base = b["run_name"].split("/real_time")[0]
        scale = {"ns": 1e-6, "us": 1e-3, "ms": 1.0, "s": 1e3}[b["time_unit"]]
        runs.setdefault(base, []).append(b["real_time"] * scale)
    rows = []
    for base, ms in runs.items():
        name, extra = collect.NAMES.get(base, (base, {}))
        med = float(np.median(ms))
        parts = base.split("/")
        desc = base
        if parts[0] in ("BM_SplatForward", "BM_SplatForwardBackward") and len(parts) >= 4:
            desc = "%s Gaussians @ %s², %s" % (format(int(parts[1]), ","), parts[2], extra.get("view", ""))
        rows.append([name, desc, fmt(med, 3), fmt(min(ms), 3), len(ms), fmt(1000 / med, 3), R.cite(cid)])
    md = ["## Splat benchmark (`splat_bench`, Google Benchmark)",
          "The renderer's own benchmark (bench/splat_bench.cpp: the default body's surface Gaussians, opacity 0.5, "
          "a camera 2.6 m away, 45° FOV, 2 threads), its JSON in `splat_bench.json`; record names as "
          "bench/collect.py. %s" % ("Quick mode: the 6,890-Gaussian front cases only, short runs." if QUICK else
                                   "3 repetitions of every case."), "",
          table(["record", "case", "median ms", "min ms", "runs", "per second", "command"], rows), ""]
    return md, {}


# ---------------------------------------------------------------------------------------------------- CLIP
def stage_clip(R, out, refined, palette_prompt):
    url = os.environ["CLIP_URL"]
    model = os.environ.get("CLIP_MODEL", "clip")
    rows = []
    for label, ply in (("start (random colours)", R.w("refine_init.ply")),
                       ("after palette refinement", refined["palette"])):
        tag = os.path.basename(ply).replace(".ply", "")
        _, cid = R.run([R.tool("evalfid"), "clip", "--clip-server", url, "--clip-model", model, "--ply", ply,
                        "--prompt", palette_prompt, "-o", R.w("clip_%s.json" % tag), "-q"])
        rows.append([label, fmt(load_json(R.w("clip_%s.json" % tag)).get("clip_s")), R.cite(cid)])
    return ["## CLIP-S (`CLIP_URL`)", "`evalfid clip --clip-server %s` (120 azimuths, elevation 15°, radius 4, 10 "
            "views) for the prompt \"%s\"." % (url, palette_prompt), "",
            table(["PLY", "CLIP-S", "command"], rows), ""], {}


# ---------------------------------------------------------------------------------------------------- report
def main():
    build, out = sys.argv[1], sys.argv[2]
    os.makedirs(out, exist_ok=True)
    work = os.path.join(out, "work")
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    R = Runner(build, out, work)
    start = machine(build, REPO)
    t_all = time.time()
    stages = [("motion", "seed 000 Tables 2 and 3 (FID, Part-FID, ablations)", stage_motion),
              ("splats", "seed 000 Table 5 (Gaussian count vs FPS and memory)", stage_splats),
              ("refine", "seed 000 Table 6 (refinement iterations vs quality, time)", stage_refine),
              ("avatargo", "AvatarGO penetration (plain vs optimised)", stage_avatargo),
              ("splat_bench", "the splat benchmark", stage_splat_bench)]
    sections, timings, ctx = [], [], {}
    try:
        n = len(stages) + (1 if os.environ.get("CLIP_URL") else 0)
        for k, (name, what, fn) in enumerate(stages, 1):
            R.stage = name
            progress("stage %d/%d: %s ..." % (k, n, what))
            t0 = time.time()
            md, extra = fn(R, out)
            ctx.update(extra)
            sections += md
            timings.append((name, time.time() - t0))
            progress("stage %d/%d: %s done in %.1f s" % (k, n, name, timings[-1][1]))
        if os.environ.get("CLIP_URL"):
            R.stage = "clip"
            progress("stage %d/%d: CLIP-S through CLIP_URL ..." % (n, n))
            t0 = time.time()
            md, _ = stage_clip(R, out, ctx["refined"], ctx["palette_prompt"])
            sections += md
            timings.append(("clip", time.time() - t0))
            progress("stage %d/%d: clip done in %.1f s" % (n, n, timings[-1][1]))
    except Failure as e:
        print("reproduce: " + str(e), file=sys.stderr)
        return 1
    end = machine(build, REPO)
    total = time.time() - t_all
    mode = "quick (REPRODUCE_QUICK=1)" if QUICK else "full"
    env_used = {k: os.environ[k] for k in ("REPRODUCE_CORPUS", "REPRODUCE_MODELS", "GUIDANCE_URL", "GUIDANCE_MODEL",
                                          "GUIDANCE_PROMPT", "CLIP_URL", "CLIP_MODEL") if os.environ.get(k)}
    head = ["# Reproduction report — the seed tables on this machine",
            "", "Generated by `scripts/reproduce.sh` (`make reproduce`), mode **%s**, in %.0f s. Every number below "
            "was produced in this run by the project's binaries; the command behind it is cited as [#k] and listed "
            "under *Commands* at the end ($BUILD = `%s`, $WORK = `%s`). Seed-paper figures are quoted only as "
            "labelled anchors." % (mode, total, os.path.abspath(build), os.path.abspath(work)), "",
            "## Machine", "",
            table(["", ""], [["CPU", start["cpu"]], ["cores", start["cores"]], ["memory", "%s GB" % start["memory_gb"]],
                             ["vector extensions", ", ".join(start["isa"])],
                             ["load average (1, 5, 15 min) at start", ", ".join(map(str, start["load_average"]))],
                             ["load average at end", ", ".join(map(str, end["load_average"]))],
                             ["compiler", start["compiler"]], ["build type", start["build_type"]],
                             ["git commit", "%s (%s tree) %s" % (start["commit"], start["tree"], start["subject"])],
                             ["date", "%s → %s" % (start["date_utc"], end["date_utc"])],
                             ["platform", start["platform"]], ["python", start["python"]],
                             ["variables", ", ".join("%s=%s" % kv for kv in env_used.items()) or "none (defaults)"]]),
            "", "Stage wall times: " + ", ".join("%s %.1f s" % t for t in timings) + ".",
            "Timings were taken on a machine shared with other jobs (see the load average); they are not "
            "idle-machine figures.", ""]
    cmds = ["## Commands", ""] + ["%d. [%s, %.2f s] `%s`" % (cid, stage, dt, text)
                                  for cid, stage, text, dt in R.commands]
    with open(os.path.join(out, "report.md.tmp"), "w") as f:
        f.write("\n".join(head + sections + cmds) + "\n")
    os.replace(os.path.join(out, "report.md.tmp"), os.path.join(out, "report.md"))
    json.dump({"machine_start": start, "machine_end": end, "mode": mode, "seconds": total,
               "stages": dict(timings), "variables": env_used,
               "commands": [{"id": c, "stage": s, "command": t, "seconds": d} for c, s, t, d in R.commands]},
              open(os.path.join(out, "provenance.json"), "w"), indent=1)
    progress("wrote %s (%.0f s)" % (os.path.join(out, "report.md"), total))
    return 0


if __name__ == "__main__":
    sys.exit(main())
