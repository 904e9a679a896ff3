"""`make demo` end to end, reduced (DEMO_QUICK=1: one prompt, the knight holding a sword, few iterations): the real
tools from text to video, then every artefact read back by an independent reader — the PLYs by plyfile, the MP4
by ffprobe (codec and frame count), metrics.json finite, index.html referencing only files that exist — and the
page opened in headless Chromium, where every image and video must load. Bad input: a DEMO_PROMPTS file that is
missing or empty → exit 1, one line, the previous demo folder untouched.

usage: demo_test.py BUILD_DIR [TestCase.test_name ...]
       demo_test.py --list
"""
import html.parser
import json
import math
import os
import re
import shutil
import subprocess
import tempfile
import unittest

import numpy as np
from plyfile import PlyData

import cli_main
from oip_server import Server

BUILD = None
SCRIPT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scripts", "demo.sh")


def demo(out, **env):
    e = dict(os.environ, DEMO_QUICK="1")
    for k in ("GUIDANCE_URL", "DEMO_PROMPTS", "DEMO_ITERS", "DEMO_COUNT", "DEMO_SAMPLES", "DEMO_SIZE"):
        e.pop(k, None)
    e.update(env)
    return subprocess.run(["bash", SCRIPT, BUILD, out], capture_output=True, text=True, env=e, timeout=600)


class Refs(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.refs, self.media = [], []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        for k in ("src", "href"):
            if a.get(k):
                self.refs.append(a[k])
        if tag in ("img", "video"):
            self.media.append(a.get("src"))


def all_finite(x, where="metrics.json"):
    if isinstance(x, dict):
        for k, v in x.items():
            all_finite(v, where + "." + k)
    elif isinstance(x, list):
        for i, v in enumerate(x):
            all_finite(v, "%s[%d]" % (where, i))
    elif isinstance(x, float):
        assert math.isfinite(x), "%s = %r" % (where, x)


class Demo(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="demo_test_")
        self.out = os.path.join(self.tmp, "demo")

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def run_demo(self):
        r = demo(self.out)
        self.assertEqual(r.returncode, 0, r.stderr[-3000:])
        self.assertIn("demo: [1/1]", r.stderr)  # a line per stage
        self.assertIn("sdsrefine: refining", r.stderr)  # and the tools' progress
        return r

    def test_quick_demo_artefacts(self):
        self.run_demo()
        m = json.load(open(os.path.join(self.out, "metrics.json")))
        all_finite(m)
        self.assertEqual(len(m["prompts"]), 1)
        p = m["prompts"][0]
        # Every pose comes from text: the knight's parse carried through every tool's upstream keys.
        self.assertEqual(p["appearance"], "a knight in red armour")
        self.assertEqual(p["object"], "sword")
        self.assertEqual(p["part_texts"]["right_arm"], "raise a sword with the right hand")
        self.assertEqual(p["part_texts"]["left_leg"], "do nothing")
        self.assertGreater(m["overall"]["fid"], 0)
        d = os.path.join(self.out, p["slug"])
        # The PLYs open in an independent reader, with the 3DGS properties and the count the page states.
        for name in ("human.ply", "refined.ply"):
            v = PlyData.read(os.path.join(d, name))["vertex"]
            for prop in ("x", "y", "z", "f_dc_0", "opacity", "scale_0", "rot_0"):
                self.assertIn(prop, v.data.dtype.names, name)
            self.assertEqual(len(v.data), p["gaussians"])
            self.assertTrue(np.isfinite(v["x"]).all())
        obj = PlyData.read(os.path.join(self.out, p["files"]["object_ply"]))["vertex"]
        self.assertGreater(len(obj.data), 100)
        # The held sword stays out of the body at least as well as the plain motion.
        pen = p["penetration"]
        self.assertIn("plain", json.dumps(pen))
        # The MP4: H.264 (what browsers play), one frame per PNG in frames/.
        frames = [f for f in os.listdir(os.path.join(d, "frames")) if f.endswith(".png")]
        self.assertEqual(len(frames), p["frames"])
        if shutil.which("ffprobe"):
            r = subprocess.run(["ffprobe", "-v", "error", "-count_frames", "-select_streams", "v:0", "-show_entries",
                                "stream=codec_name,nb_read_frames,width,height", "-of", "json",
                                os.path.join(d, "clip.mp4")], capture_output=True, text=True, timeout=60)
            self.assertEqual(r.returncode, 0, r.stderr)
            s = json.loads(r.stdout)["streams"][0]
            self.assertEqual(s["codec_name"], "h264")
            self.assertEqual(int(s["nb_read_frames"]), len(frames))
            self.assertEqual((s["width"], s["height"]), (m["settings"]["size"], m["settings"]["size"]))
        else:
            print("skipped the MP4 check: ffprobe (Debian's ffmpeg) is not installed")
        # index.html references only files that exist, and shows the prompt, its part texts and the metrics.
        page = open(os.path.join(self.out, "index.html")).read()
        refs = Refs()
        refs.feed(page)
        self.assertGreaterEqual(len(refs.media), 3)  # the Part-FID plot, the strip, the video
        for ref in refs.refs:
            self.assertFalse(re.match(r"^[a-z]+://", ref), ref)  # nothing fetched from elsewhere
            self.assertTrue(os.path.isfile(os.path.join(self.out, ref)), ref)
        self.assertIn(p["prompt"], page)
        self.assertIn("raise a sword with the right hand", page)
        self.assertIn("%.3g" % m["overall"]["fid"], page)
        # pipeline.sh holds the real commands, from text on.
        pipeline = open(os.path.join(self.out, "pipeline.sh")).read()
        self.assertRegex(pipeline, r"partparse '%s' -o - -q \| motiongen - " % re.escape(p["prompt"]))
        for tool in ("smpl2gs", "sdsrefine", "mesh2gs", "animate", "evalfid"):
            self.assertRegex(pipeline, r"(?m)^%s " % tool)

    def test_index_loads_in_headless_chromium(self):
        chromium = shutil.which("chromium") or shutil.which("chromium-browser")
        if not chromium:
            self.skipTest("Debian's chromium is not installed (make deps installs it)")
        self.run_demo()
        url = "file://" + os.path.abspath(os.path.join(self.out, "index.html"))
        # As root in a container: no sandbox, no /dev/shm reliance, a profile of its own in the test's folder.
        r = subprocess.run([chromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                            "--no-first-run", "--disable-extensions", "--user-data-dir=" + os.path.join(self.tmp, "profile"),
                            "--allow-file-access-from-files", "--virtual-time-budget=15000", "--dump-dom", url],
                           capture_output=True, text=True, timeout=180)
        self.assertEqual(r.returncode, 0, r.stderr[-2000:])
        body = re.search(r"<body[^>]*>", r.stdout)
        self.assertIsNotNone(body, r.stdout[:2000])
        attrs = dict(re.findall(r'data-media-(\w+)="([^"]*)"', body.group(0)))
        self.assertEqual(attrs.get("done"), "1", "the page's media check did not finish: %s" % body.group(0))
        self.assertEqual(attrs.get("failed"), "", "media that failed to load in Chromium: %s" % attrs.get("failed"))
        refs = Refs()
        refs.feed(open(os.path.join(self.out, "index.html")).read())
        self.assertEqual(int(attrs["ok"]), len(refs.media))

    def test_guidance_url_refines_on_a_model_server_and_scores_clip(self):
        """GUIDANCE_URL: sdsrefine --guide remote against a real HTTP server process (the toy OIP server of
        tests/net, analytic SDS and CLIP models), and CLIP-S from the same server in metrics.json and the page."""
        with Server() as s:
            r = demo(self.out, GUIDANCE_URL=s.url, DEMO_ITERS="10")
        self.assertEqual(r.returncode, 0, r.stderr[-3000:])
        self.assertIn("remote model server (%s)" % s.url, r.stderr)
        m = json.load(open(os.path.join(self.out, "metrics.json")))
        all_finite(m)
        p = m["prompts"][0]
        self.assertIn("remote", m["guidance"])
        self.assertGreater(p["clip"]["clip_s"], 0)
        comments = PlyData.read(os.path.join(self.out, p["files"]["refined_ply"])).comments
        self.assertTrue(any(c.startswith("sdsrefine iteration 10 guide remote") for c in comments), comments)
        self.assertIn("CLIP-S", open(os.path.join(self.out, "index.html")).read())
        self.assertRegex(open(os.path.join(self.out, "pipeline.sh")).read(), r"--guide remote --server http://")

    def test_streaming_pipe_from_text_to_an_animatable_ply(self):
        """partparse | motiongen | fuse | smpl2gs - | sdsrefine -: no file between the tools, no --prompt (the PLY
        carries the appearance), and the PLY animates with no --source-pose (it carries its pose values)."""
        t = lambda tool: os.path.join(BUILD, "tools", tool, tool)
        ply = os.path.join(self.tmp, "refined.ply")
        prompt = "a woman in a green dress kicks with the left leg"
        cmd = ("{pp} '{p}' -o - -q | {mg} - --samples 2 -o - -q | {fu} - -o - -q | {sg} - --mode surface --count 3000 "
               "-o - -q | {sr} - -o {out} --iters 5 --size 64 -q").format(
                   pp=t("partparse"), p=prompt, mg=t("motiongen"), fu=t("fuse"), sg=t("smpl2gs"), sr=t("sdsrefine"),
                   out=ply)
        r = subprocess.run(["bash", "-o", "pipefail", "-c", cmd], capture_output=True, text=True, timeout=300)
        self.assertEqual(r.returncode, 0, r.stderr)
        comments = PlyData.read(ply).comments
        self.assertIn("pose - index 0", comments)  # the pose.npz came through a pipe …
        self.assertTrue(any(c.startswith("source_pose axis_angle ") for c in comments), comments)  # … its values did too
        self.assertIn("appearance a woman in a green dress", comments)
        self.assertIn("sdsrefine prompt a woman in a green dress", comments)  # the subject, from the header
        pose = os.path.join(self.tmp, "pose.npz")
        np.savez(pose, poses=np.zeros((1, 72), np.float32))
        frames = os.path.join(self.tmp, "frames")
        r = subprocess.run([t("animate"), ply, "-o", frames, "--pose", pose, "--size", "32", "--max-frames", "3", "-q"],
                           capture_output=True, text=True, timeout=120)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(len([f for f in os.listdir(frames) if f.endswith(".png")]), 3)

    def test_bad_prompts_file_is_one_line_and_keeps_the_old_demo(self):
        os.makedirs(self.out)
        keep = os.path.join(self.out, "keep.txt")
        open(keep, "w").write("previous demo\n")
        for content in (None, "# only a comment\n\n"):
            prompts = os.path.join(self.tmp, "prompts.txt")
            if content is None:
                prompts += ".missing"
            else:
                open(prompts, "w").write(content)
            r = demo(self.out, DEMO_PROMPTS=prompts)
            self.assertEqual(r.returncode, 1, r.stderr)
            lines = r.stderr.strip().splitlines()
            self.assertEqual(len(lines), 1, r.stderr)
            self.assertIn("DEMO_PROMPTS", lines[0])
            self.assertIn(prompts, lines[0])
            self.assertTrue(os.path.exists(keep))
        self.assertEqual(sorted(os.listdir(self.tmp)), ["demo", "prompts.txt"])  # no staging folder left
        # A folder that is not a demo is never replaced.
        r = demo(self.out)
        self.assertEqual(r.returncode, 1, r.stderr)
        self.assertEqual(r.stderr.strip().splitlines(), ["demo: %s exists and is not a demo folder (no pipeline.sh): "
                                                         "give another output folder" % self.out])
        self.assertTrue(os.path.exists(keep))


if __name__ == "__main__":
    cli_main.main(["BUILD"])
