#!/usr/bin/env python3
"""make demo's last step: metrics.json and index.html for the demo folder scripts/demo.sh filled.

    demo_report.py DEMO_DIR --guide NAME --iters N --count N --samples N --size N --seed N --total-ms MS
    demo_report.py --concat-poses OUT.npz POSE.npz...     (the `poses` of several files as one, for evalfid)
    demo_report.py --object-flags TABLE.json NAME CONTACT  (animate's flags for a shipped object, a word a line)

Reads DEMO_DIR/manifest.tsv (slug, prompt per line) and, per prompt, pose.npz (the upstream keys every tool
carries: prompt, text, appearance, part texts, object), refined.ply's header, frames/, penetration.json and
clip.json when present, evalfid.json (FID over all prompts' samples) and stage_times.tsv. Writes
DEMO_DIR/metrics.json and DEMO_DIR/index.html; the page references only files that exist (checked here) and
carries a small script that reports in the page whether every image and video loaded (the CTest check opens it
in headless Chromium and reads that report).
"""
import argparse
import datetime
import html
import json
import math
import os
import sys

import numpy as np

PARTS = ["head", "left_arm", "right_arm", "torso", "left_leg", "right_leg"]


def fail(msg):
    print(f"demo_report: {msg}", file=sys.stderr)
    sys.exit(1)


def ply_vertex_count(path):
    with open(path, "rb") as f:
        head = f.read(65536)
    end = head.find(b"end_header")
    if end < 0:
        fail(f"{path}: no end_header in the PLY header")
    for line in head[:end].decode("ascii", "replace").splitlines():
        words = line.split()
        if words[:2] == ["element", "vertex"]:
            return int(words[2])
    fail(f"{path}: no 'element vertex' in the PLY header")


def text(d, key):
    return str(d[key]) if key in d.files else ""


def finite(x):
    """JSON-safe: NaN/Inf are not JSON, and a metric that is not finite is a failure upstream."""
    if isinstance(x, dict):
        return {k: finite(v) for k, v in x.items()}
    if isinstance(x, list):
        return [finite(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        fail(f"a metric is not finite: {x}")
    return x


def sample_spread(d):
    """Mean pairwise distance (m, RMS over the 24 joints) between the prompt's samples, pelvis-relative joints."""
    if "joints" not in d.files or d["joints"].shape[0] < 2:
        return None
    j = d["joints"].astype(np.float64)
    j = j - j[:, :1]
    n = j.shape[0]
    dists = [np.sqrt(np.mean(np.sum((j[a] - j[b]) ** 2, axis=-1))) for a in range(n) for b in range(a + 1, n)]
    return float(np.mean(dists))


def concat_poses(out, paths):
    """The `poses` of several pose.npz files as one (evalfid --gen takes one file)."""
    poses = [np.load(p)["poses"] for p in paths]
    np.savez(out, poses=np.concatenate(poses).astype(np.float32))


def object_flags(table, name, contact):
    """animate's placement flags for a shipped object (data/objects/objects.json), one word a line."""
    t = json.load(open(table))
    if name not in t:
        return
    e = dict(t[name])
    e.update(e.get("left_hand", {}) if "left" in contact else {})
    print("--object-size\n%g" % e["size"])
    print("--object-rotation\n" + ",".join("%g" % v for v in e["rotation"]))
    print("--object-offset\n" + ",".join("%g" % v for v in e["offset"]))


def main():
    if len(sys.argv) > 2 and sys.argv[1] == "--concat-poses":
        return concat_poses(sys.argv[2], sys.argv[3:])
    if len(sys.argv) == 5 and sys.argv[1] == "--object-flags":
        return object_flags(*sys.argv[2:])
    ap = argparse.ArgumentParser()
    ap.add_argument("dir")
    for k in ("guide",):
        ap.add_argument(f"--{k}", required=True)
    for k in ("iters", "count", "samples", "size", "seed", "total-ms"):
        ap.add_argument(f"--{k}", type=int, required=True)
    a = ap.parse_args()
    root = a.dir

    times = {}
    with open(os.path.join(root, "stage_times.tsv")) as f:
        for line in f:
            if line.strip():
                name, ms = line.rstrip("\n").split("\t")
                times[name] = int(ms) / 1000.0

    prompts = []
    with open(os.path.join(root, "manifest.tsv")) as f:
        for line in f:
            if not line.strip():
                continue
            slug, prompt = line.rstrip("\n").split("\t", 1)
            d = np.load(os.path.join(root, slug, "pose.npz"))
            names = [str(x) for x in d["part_names"]] if "part_names" in d.files else PARTS
            part_texts = dict(zip(names, (str(x) for x in d["part_texts"])))
            frames = sorted(x for x in os.listdir(os.path.join(root, slug, "frames")) if x.endswith(".png"))
            entry = {
                "slug": slug,
                "prompt": prompt,
                "text": text(d, "text"),
                "appearance": text(d, "appearance"),
                "object": text(d, "object"),
                "contact_part": text(d, "contact_part"),
                "parser": text(d, "parser"),
                "part_texts": part_texts,
                "samples": int(d["poses"].shape[0]),
                "sample_spread_m": sample_spread(d),
                "gaussians": ply_vertex_count(os.path.join(root, slug, "refined.ply")),
                "frames": len(frames),
                "seconds": {k.split("/", 1)[1]: v for k, v in times.items() if k.startswith(slug + "/")},
                "files": {
                    "pose": f"{slug}/pose.npz",
                    "human_ply": f"{slug}/human.ply",
                    "refined_ply": f"{slug}/refined.ply",
                    "body_mesh": f"{slug}/body.ply",
                    "turntable": f"{slug}/turntable.png",
                    "video": f"{slug}/clip.mp4",
                    "seq": f"{slug}/seq.npz",
                },
            }
            pen = os.path.join(root, slug, "penetration.json")
            if os.path.exists(pen):
                entry["penetration"] = json.load(open(pen))
                entry["files"]["penetration"] = f"{slug}/penetration.json"
                obj = os.path.join("objects", entry["object"] + ".ply")
                if os.path.exists(os.path.join(root, obj)):
                    entry["files"]["object_ply"] = obj
            clip = os.path.join(root, slug, "clip.json")
            if os.path.exists(clip):
                entry["clip"] = json.load(open(clip))
            prompts.append(entry)
    if not prompts:
        fail(f"{root}/manifest.tsv: no prompts")

    ev = json.load(open(os.path.join(root, "evalfid.json")))
    overall = {
        "fid": ev["fid"],
        "part_fid": ev.get("part_fid", {}),
        "diversity": ev.get("diversity"),
        "diversity_real": ev.get("diversity_real"),
        "n_generated": ev["protocol"]["gen"]["n"],
        "n_real": ev["protocol"]["real"]["n"],
        "reference": "the embedded corpus's test split (motiongen corpus --synthetic --split test --seed 1)",
        "features": ev["protocol"].get("pose_features", ""),
        "regularised": ev["protocol"].get("regularised", False),
    }
    metrics = finite({
        "generated": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "guidance": a.guide,
        "settings": {"iters": a.iters, "gaussians": a.count, "samples_per_prompt": a.samples, "size": a.size,
                     "seed": a.seed},
        "seconds_total": a.total_ms / 1000.0,
        "overall": overall,
        "prompts": prompts,
    })
    with open(os.path.join(root, "metrics.json"), "w") as f:
        json.dump(metrics, f, indent=2)
        f.write("\n")
    write_html(root, metrics)


def fmt(x, digits=3):
    return "–" if x is None else f"{x:.{digits}g}"


def write_html(root, m):
    e = html.escape
    refs = []

    def ref(path):
        if not os.path.exists(os.path.join(root, path)):
            fail(f"{root}/{path}: index.html would reference a missing file")
        refs.append(path)
        return e(path)

    o = m["overall"]
    part_rows = "".join(f"<tr><td>{e(p)}</td><td>{fmt(v)}</td></tr>" for p, v in o["part_fid"].items())
    cards = []
    for p in m["prompts"]:
        f = p["files"]
        parts = "".join(
            f'<tr class="{"rest" if t == "do nothing" else "active"}"><td>{e(k)}</td><td>{e(t)}</td></tr>'
            for k, t in p["part_texts"].items())
        facts = [("whole-body text", p["text"]), ("appearance", p["appearance"] or "–"),
                 ("held object", f'{p["object"]} ({p["contact_part"]})' if p["object"] else "–"),
                 ("Gaussians", f'{p["gaussians"]:,}'), ("frames", str(p["frames"])),
                 ("sample spread", f'{fmt(p["sample_spread_m"])} m over {p["samples"]} samples'),
                 ("time", ", ".join(f"{k} {v:.1f} s" for k, v in p["seconds"].items()))]
        if "penetration" in p:
            pen = p["penetration"]
            def inside(which):
                v = pen.get(which, {}).get("inside_fraction", pen.get("overall", {}).get(which, {}).get("inside_fraction"))
                return "–" if v is None else f"{100 * v:.1f} %"
            facts.append(("object inside the body", f'plain {inside("plain")} → optimised {inside("optimised")}'))
        if "clip" in p:
            facts.append(("CLIP-S (model server)", fmt(p["clip"].get("clip_s"))))
        fact_rows = "".join(f"<tr><th>{e(k)}</th><td>{e(v)}</td></tr>" for k, v in facts)
        links = " · ".join(f'<a href="{ref(f[k])}">{e(label)}</a>' for k, label in
                           [("refined_ply", "refined.ply"), ("human_ply", "human.ply (before refinement)"),
                            ("body_mesh", "body mesh"), ("pose", "pose.npz"), ("seq", "seq.npz (animation)"),
                            ("object_ply", "object.ply"), ("penetration", "penetration.json")] if k in f)
        cards.append(f"""
<section class="card">
  <h2>“{e(p["prompt"])}”</h2>
  <div class="row">
    <video src="{ref(f["video"])}" controls autoplay muted loop playsinline width="{max(320, m["settings"]["size"])}"></video>
    <div>
      <table class="parts"><tr><th colspan="2">six part texts (partparse, {e(p["parser"])})</th></tr>{parts}</table>
      <table class="facts">{fact_rows}</table>
    </div>
  </div>
  <img class="strip" src="{ref(f["turntable"])}" alt="turntable of {e(p["prompt"])}">
  <p class="links">{links}</p>
</section>""")
    s = m["settings"]
    page = f"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>gaussian-humans demo</title>
<style>
body {{ font-family: system-ui, sans-serif; max-width: 1100px; margin: 2em auto; color: #222; }}
h1 {{ margin-bottom: 0.2em; }}
.card {{ border: 1px solid #ddd; border-radius: 8px; padding: 1em; margin: 1.5em 0; }}
.row {{ display: flex; gap: 1.5em; align-items: flex-start; }}
table {{ border-collapse: collapse; margin-bottom: 0.8em; }}
td, th {{ padding: 2px 8px; text-align: left; vertical-align: top; }}
.parts tr.active td {{ font-weight: 600; color: #0b5; }}
.parts tr.rest td {{ color: #888; }}
.facts th {{ color: #555; font-weight: normal; }}
.strip {{ width: 100%; margin-top: 0.5em; }}
.links {{ font-size: 90%; }}
#media-status {{ color: #888; font-size: 85%; }}
</style>
</head>
<body>
<h1>gaussian-humans demo</h1>
<p>{len(m["prompts"])} prompt(s), each through <code>partparse | motiongen | fuse</code> → <code>smpl2gs</code> →
<code>sdsrefine</code> ({e(m["guidance"])}, {s["iters"]} iterations, {s["gaussians"]:,} Gaussians) →
<code>animate</code>, on the CPU in {m["seconds_total"]:.0f} s (generated {e(m["generated"])}).
The exact commands: <a href="{ref("pipeline.sh")}">pipeline.sh</a>; every number: <a href="{ref("metrics.json")}">metrics.json</a>.
The PLYs are INRIA 3DGS files: any 3DGS viewer opens them.</p>
<h3>Pose metrics over all prompts' samples</h3>
<div class="row">
<table class="facts">
<tr><th>FID</th><td>{fmt(o["fid"])} ({o["n_generated"]} generated vs {o["n_real"]} poses of {e(o["reference"])}{"; regularised: fewer samples than feature dimensions" if o["regularised"] else ""})</td></tr>
<tr><th>diversity</th><td>{fmt(o["diversity"])} (corpus: {fmt(o["diversity_real"])})</td></tr>
<tr><th>features</th><td>{e(o["features"])}</td></tr>
</table>
<table class="facts"><tr><th colspan="2">Part-FID</th></tr>{part_rows}</table>
<img src="{ref("part_fid.png")}" alt="Part-FID per body part" width="360">
</div>
{"".join(cards)}
<p id="media-status">checking images and videos…</p>
<script>
// Reports in the page whether every image and video loaded (read by the headless-Chromium test).
(function () {{
  const media = Array.from(document.querySelectorAll("img, video"));
  let ok = 0, failed = [];
  const settle = () => {{
    if (ok + failed.length < media.length) return;
    const el = document.getElementById("media-status");
    el.textContent = failed.length ? "failed to load: " + failed.join(", ") : "all " + ok + " images and videos loaded";
    document.body.dataset.mediaOk = ok;
    document.body.dataset.mediaFailed = failed.join(" ");
    document.body.dataset.mediaDone = "1";
  }};
  media.forEach(m => {{
    const src = m.getAttribute("src");
    const good = () => {{ ok++; settle(); }}, bad = () => {{ failed.push(src); settle(); }};
    if (m.tagName === "IMG") {{
      if (m.complete) {{ (m.naturalWidth > 0 ? good : bad)(); }}
      else {{ m.addEventListener("load", good); m.addEventListener("error", bad); }}
    }} else if (m.readyState >= 2) {{ good(); }}
    else {{ m.addEventListener("loadeddata", good); m.addEventListener("error", bad); }}
  }});
  settle();
}})();
</script>
</body>
</html>
"""
    with open(os.path.join(root, "index.html"), "w") as f:
        f.write(page)


if __name__ == "__main__":
    main()
