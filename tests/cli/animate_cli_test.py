"""CLI tests of the real animate binary: a pose clip and an AMASS motion end to end (frames, cameras.json, MP4,
seq.npz read back with numpy), a PLY made in a posed body animating like one made at rest, a PLY without
binding, and bad input → exit 1 with one stderr line naming the file and field and no frames folder; usage
errors → exit 2.

usage: animate_cli_test.py ANIMATE_BINARY SMPL2GS_BINARY [TestCase.test_name ...]
       animate_cli_test.py --list
"""
import json
import os
import subprocess
import tempfile
import unittest

import numpy as np
from numpy.lib.recfunctions import repack_fields
from plyfile import PlyData, PlyElement

import cli_main

BIN = None
SMPL2GS = None


def run(args, env=None, binary=None):
    e = dict(os.environ)
    if env:
        e.update(env)
    return subprocess.run([binary or BIN] + args, capture_output=True, env=e, timeout=240)


def center_of(ply_path):
    for c in PlyData.read(ply_path).comments:
        if c.startswith("center "):
            return np.array([float(x) for x in c.split()[1:4]])
    return np.zeros(3)


def motion_npz(path, frames=30, width=156, rate=60.0, nan=False):
    poses = np.zeros((frames, width), np.float32)
    t = np.arange(frames) / max(frames - 1, 1)
    poses[:, 0] = np.pi / 2  # standing in AMASS's Z-up world: the Y-up body turned +90° about X
    poses[:, 3 * 4] = 0.8 * t  # left knee bends over the clip
    poses[:, 3 * 18 + 1] = -1.0 * t  # left elbow
    if nan and frames:
        poses[frames // 2, 7] = np.nan
    np.savez(path, poses=poses, trans=np.zeros((frames, 3), np.float32), betas=np.zeros(16, np.float32),
             mocap_framerate=np.array(rate), gender=np.array("neutral"))


def pose_npz(path, n=1, seed=0):
    rng = np.random.default_rng(seed)
    poses = rng.normal(0, 0.25, (n, 72)).astype(np.float32)
    poses[:, :3] = 0
    np.savez(path, poses=poses, betas=np.zeros((n, 10), np.float32), trans=np.zeros((n, 3), np.float32),
             text=np.array("a person waves"))


def box_ply(path, n=6):
    """Gaussians on the surface of a unit cube, n × n per face (an object PLY without binding)."""
    g = (np.arange(n) + 0.5) / n - 0.5
    pts = []
    for axis in range(3):
        for side in (-0.5, 0.5):
            for a in g:
                for b in g:
                    p = [0.0, 0.0, 0.0]
                    p[axis], p[(axis + 1) % 3], p[(axis + 2) % 3] = side, a, b
                    pts.append(p)
    pts = np.array(pts, np.float32)
    names = ["x", "y", "z", "nx", "ny", "nz", "f_dc_0", "f_dc_1", "f_dc_2", "opacity", "scale_0", "scale_1",
             "scale_2", "rot_0", "rot_1", "rot_2", "rot_3"]
    v = np.zeros(len(pts), dtype=[(k, "f4") for k in names])
    v["x"], v["y"], v["z"] = pts.T
    v["f_dc_0"] = 1.4
    v["opacity"] = 3.0
    v["scale_0"] = v["scale_1"] = v["scale_2"] = np.log(0.5 / n)
    v["rot_0"] = 1
    PlyData([PlyElement.describe(v, "vertex")]).write(path)
    return len(pts)


def write_png(path, grey):
    """An 8-bit greyscale PNG from a (H,W) array in [0,1] (no imaging library in the test env)."""
    import struct
    import zlib
    h, w = grey.shape
    raw = b"".join(b"\x00" + bytes((np.clip(row, 0, 1) * 255).astype(np.uint8)) for row in grey)

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0)) +
                chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


class Base(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.d = self.tmp.name

    def tearDown(self):
        self.tmp.cleanup()

    def p(self, name):
        return os.path.join(self.d, name)

    def human(self, name="human.ply", pose=None):
        args = ["-o", self.p(name), "-q"] + ([pose] if pose else [])
        r = run(args, binary=SMPL2GS)
        self.assertEqual(r.returncode, 0, r.stderr)
        return self.p(name)


class Good(Base):
    def test_help_and_version(self):
        r = run(["--help"])
        self.assertEqual(r.returncode, 0)
        for opt in (b"--motion", b"--pose", b"--body", b"--video", b"--export-npz", b"--fps", b"--size"):
            self.assertIn(opt, r.stdout)
        self.assertEqual(r.stderr, b"")
        r = run(["--version"])
        self.assertEqual(r.returncode, 0)
        self.assertTrue(r.stdout.startswith(b"animate "))

    def test_pose_clip_writes_frames_video_and_seq(self):
        ply = self.human()
        pose_npz(self.p("pose.npz"))
        frames, video, seq = self.p("frames"), self.p("clip.mp4"), self.p("seq.npz")
        r = run([ply, "-o", frames, "--pose", self.p("pose.npz"), "--fps", "10", "--seconds", "0.5", "--size", "64",
                 "--video", video, "--export-npz", seq, "--depth", "-q"])
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(r.stderr, b"")
        # 0.5 s in, 0.25 s hold, 0.5 s out at 10 fps: 13 frames at k/10 s and the last at 1.25 s.
        names = sorted(os.listdir(frames))
        self.assertEqual([n for n in names if n.endswith(".png")], ["%04d.png" % i for i in range(14)])
        self.assertEqual(len([n for n in names if n.endswith("_depth.exr")]), 14)
        cams = json.load(open(os.path.join(frames, "cameras.json")))["cameras"]
        self.assertEqual(len(cams), 14)
        self.assertEqual(cams[0]["width"], 64)
        self.assertGreater(os.path.getsize(video), 1000)
        z = np.load(seq)
        n = PlyData.read(ply)["vertex"].count
        self.assertEqual(z["means"].shape, (14, n, 3))
        self.assertEqual(z["rotations"].shape, (14, n, 4))
        self.assertEqual(z["means"].dtype, np.float32)
        self.assertEqual(float(z["fps"]), 10.0)
        self.assertEqual(str(z["text"]), "a person waves")  # upstream keys carried
        self.assertEqual(z["poses"].shape, (14, 72))
        self.assertEqual(z["betas"].ndim, 1)  # the clip's one shape, not the pose file's per-pose rows
        self.assertNotIn("joints", z.files)
        np.testing.assert_allclose(np.linalg.norm(z["rotations"], axis=2), 1.0, atol=1e-5)
        # The clip starts and ends at the relaxed pose and reaches the pose in the middle.
        np.testing.assert_allclose(z["means"][0], z["means"][-1], atol=1e-5)
        self.assertGreater(np.abs(z["means"][6] - z["means"][0]).max(), 0.02)

    def test_amass_motion_is_resampled(self):
        ply = self.human()
        motion_npz(self.p("motion.npz"), frames=31, rate=60.0)
        seq = self.p("seq.npz")
        r = run([ply, "-o", self.p("frames"), "--motion", self.p("motion.npz"), "--fps", "30", "--size", "32",
                 "--export-npz", seq, "-q"])
        self.assertEqual(r.returncode, 0, r.stderr)
        z = np.load(seq)
        self.assertEqual(z["means"].shape[0], 16)  # 0.5 s at 30 fps
        # Frame 0 is the rest pose (zero rotations): the PLY itself.
        v = PlyData.read(ply)["vertex"]
        xyz = np.stack([v["x"], v["y"], v["z"]], 1)
        np.testing.assert_allclose(z["means"][0], xyz, atol=1e-5)
        self.assertGreater(np.abs(z["means"][-1] - xyz).max(), 0.05)

    def test_posed_ply_animates_like_rest_ply(self):
        pose_npz(self.p("made.npz"), seed=3)
        rest = self.human("rest.ply")
        posed = self.human("posed.ply", pose=self.p("made.npz"))
        motion_npz(self.p("motion.npz"), frames=11, rate=30.0)
        out = {}
        for name, ply in (("rest", rest), ("posed", posed)):
            seq = self.p(name + ".npz")
            r = run([ply, "-o", self.p(name), "--motion", self.p("motion.npz"), "--size", "16", "--no-png",
                     "--export-npz", seq, "-q"])
            self.assertEqual(r.returncode, 0, r.stderr)
            out[name] = np.load(seq)["means"] + center_of(ply)
        np.testing.assert_allclose(out["rest"], out["posed"], atol=1e-4)

    def test_ply_without_binding_uses_nearest_vertex(self):
        ply = self.human()
        src = PlyData.read(ply)
        v = src["vertex"].data
        keep = [n for n in v.dtype.names if n and not n.startswith("bind_") and n != "part"]
        plain = self.p("plain.ply")
        PlyData([PlyElement.describe(repack_fields(v[keep]), "vertex")], comments=src.comments).write(plain)
        motion_npz(self.p("motion.npz"), frames=5, rate=30.0)
        r = run([plain, "-o", self.p("frames"), "--motion", self.p("motion.npz"), "--size", "16",
                 "--export-npz", self.p("a.npz"), "-q"])
        self.assertEqual(r.returncode, 0, r.stderr)
        r = run([ply, "-o", self.p("frames2"), "--motion", self.p("motion.npz"), "--size", "16",
                 "--export-npz", self.p("b.npz"), "-q"])
        self.assertEqual(r.returncode, 0, r.stderr)
        # Gaussians on the vertices: nearest-vertex LBS and the binding agree.
        np.testing.assert_allclose(np.load(self.p("a.npz"))["means"], np.load(self.p("b.npz"))["means"],
                                   atol=1e-4)


    def test_held_object_from_parts(self):
        ply = self.human()
        m = box_ply(self.p("box.ply"))
        np.savez(self.p("parts.npz"), text=np.array("a person holds a box"), object=np.array("box"),
                 contact_part=np.array("right hand"))
        np.savez(self.p("tpose.npz"), poses=np.zeros((1, 72), np.float32))
        frames, seq = self.p("frames"), self.p("seq.npz")
        r = run([ply, "-o", frames, "--pose", self.p("tpose.npz"), "--fps", "4", "--seconds", "1", "--size", "32",
                 "--object", self.p("box.ply"), "--parts", self.p("parts.npz"), "--object-size", "0.25",
                 "--object-offset", "0,-0.15,0", "--export-npz", seq, "-q"])
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(r.stderr, b"")  # -q: nothing from the solver either
        pen = json.load(open(os.path.join(frames, "penetration.json")))
        self.assertEqual(pen["contact"], "right hand")
        self.assertEqual(len(pen["frames"]), 11)  # 1 s in, 0.5 s hold, 1 s out at 4 fps, and the end
        for key in ("inside_fraction", "max_depth", "contact_distance"):
            self.assertIn(key, pen["overall"]["plain"])
            self.assertIn(key, pen["frames"][0]["optimised"])
        # The box lowered with the arm: the plain motion goes into the thigh, the optimised one does not.
        self.assertGreater(pen["overall"]["plain"]["max_depth"], 0.03)
        self.assertLess(pen["overall"]["optimised"]["max_depth"], 0.01)
        self.assertLess(pen["overall"]["optimised"]["contact_distance"], 0.02)
        z = np.load(seq)
        self.assertEqual(z["object_means"].shape, (11, m, 3))
        self.assertEqual(z["object_transforms"].shape, (11, 4, 4))


    def test_contact_mask_places_the_object_on_the_masked_side(self):
        ply = self.human()
        box_ply(self.p("box.ply"), n=3)
        np.savez(self.p("still.npz"), poses=np.zeros((2, 72), np.float32))
        xs = {}
        for side, cols in (("image_left", slice(0, 32)), ("image_right", slice(32, 64))):
            mask = np.zeros((64, 64))
            mask[:, cols] = 1
            write_png(self.p(side + ".png"), mask)
            seq = self.p(side + ".npz")
            r = run([ply, "-o", self.p(side), "--pose", self.p("still.npz"), "--size", "16", "--seconds", "0.1",
                     "--object", self.p("box.ply"), "--contact-mask", self.p(side + ".png"), "--object-size", "0.1",
                     "--export-npz", seq, "-q"])
            self.assertEqual(r.returncode, 0, r.stderr)
            xs[side] = float(np.load(seq)["object_means"][0, :, 0].mean())
        # Seen from the front the body's right side (−X) is on the image's left.
        self.assertLess(xs["image_left"], -0.1)
        self.assertGreater(xs["image_right"], 0.1)


class Bad(Base):
    def expect_failure(self, args, needles, env=None, code=1):
        frames = self.p("frames")
        r = run(args + ["-o", frames], env=env)
        self.assertEqual(r.returncode, code, r.stderr)
        if code == 1:
            lines = r.stderr.decode().strip().split("\n")
            self.assertEqual(len(lines), 1, r.stderr)
            self.assertTrue(lines[0].startswith("animate: "), lines[0])
            for n in needles:
                self.assertIn(n, lines[0])
        self.assertFalse(os.path.exists(frames))
        return r

    def test_motion_with_wrong_shape(self):
        ply = self.human()
        motion_npz(self.p("motion.npz"), width=70)
        self.expect_failure([ply, "--motion", self.p("motion.npz")], ["motion.npz", "'poses'", "(30,70)"])

    def test_motion_with_nan(self):
        ply = self.human()
        motion_npz(self.p("motion.npz"), nan=True)
        self.expect_failure([ply, "--motion", self.p("motion.npz")], ["motion.npz", "'poses'"])

    def test_motion_with_zero_frames(self):
        ply = self.human()
        motion_npz(self.p("motion.npz"), frames=0, width=72)
        self.expect_failure([ply, "--motion", self.p("motion.npz")], ["motion.npz", "'poses'", "no frames"])

    def test_motion_without_frame_rate(self):
        ply = self.human()
        np.savez(self.p("motion.npz"), poses=np.zeros((4, 72), np.float32))
        self.expect_failure([ply, "--motion", self.p("motion.npz")], ["motion.npz", "mocap_framerate"])

    def test_ply_without_binding_and_no_body_model(self):
        ply = self.human()
        src = PlyData.read(ply)
        v = src["vertex"].data
        keep = [n for n in v.dtype.names if n and not n.startswith("bind_") and n != "part"]
        plain = self.p("plain.ply")
        PlyData([PlyElement.describe(repack_fields(v[keep]), "vertex")], comments=[c for c in src.comments if not c.startswith("body ")]).write(plain)
        motion_npz(self.p("motion.npz"), frames=3)
        self.expect_failure([plain, "--motion", self.p("motion.npz")], ["plain.ply", "'bind_face'"],
                            env={"GH_BODY_MODEL": self.p("missing.npz")})

    def with_comments(self, src, name, edit):
        ply = PlyData.read(src)
        ply.comments = edit(list(ply.comments))
        ply.write(self.p(name))
        return self.p(name)

    def test_pose_comment_naming_a_missing_file(self):
        pose_npz(self.p("made.npz"))
        posed = self.human("posed.ply", pose=self.p("made.npz"))
        os.remove(self.p("made.npz"))
        motion_npz(self.p("motion.npz"), frames=3)
        # smpl2gs's source_pose comment holds the values: the file is not needed …
        r = run([posed, "--motion", self.p("motion.npz"), "-o", self.p("ok"), "--size", "16", "-q"])
        self.assertEqual(r.returncode, 0, r.stderr)
        # … but a PLY without it (an older one) names the missing file, and a damaged one the comment.
        old = self.with_comments(posed, "old.ply", lambda c: [x for x in c if not x.startswith("source_pose")])
        self.expect_failure([old, "--motion", self.p("motion.npz")], ["old.ply", "comment 'pose'", "--source-pose"])
        cut = self.with_comments(posed, "cut.ply", lambda c: [x.split(" trans")[0] for x in c])
        self.expect_failure([cut, "--motion", self.p("motion.npz")], ["cut.ply", "comment 'source_pose'", "trans"])

    def test_object_without_contact(self):
        ply = self.human()
        box_ply(self.p("box.ply"))
        np.savez(self.p("parts.npz"), text=np.array("a person waves"))
        motion_npz(self.p("motion.npz"), frames=3)
        self.expect_failure([ply, "--motion", self.p("motion.npz"), "--object", self.p("box.ply"), "--parts",
                             self.p("parts.npz")], ["parts.npz", "'contact_part'"])
        self.expect_failure([ply, "--motion", self.p("motion.npz"), "--object", self.p("box.ply")], [], code=2)
        self.expect_failure([ply, "--motion", self.p("motion.npz"), "--object", self.p("box.ply"), "--contact",
                             "tail"], [], code=2)

    def test_cameras_json_with_the_wrong_count(self):
        ply = self.human()
        motion_npz(self.p("motion.npz"), frames=5, rate=30.0)
        ok = self.p("ok")
        r = run([ply, "-o", ok, "--motion", self.p("motion.npz"), "--size", "24", "-q"])
        self.assertEqual(r.returncode, 0, r.stderr)
        cams = json.load(open(os.path.join(ok, "cameras.json")))
        self.assertEqual(len(cams["cameras"]), 5)
        one = self.p("one.json")
        json.dump({"cameras": cams["cameras"][:1]}, open(one, "w"))
        r = run([ply, "-o", self.p("single"), "--motion", self.p("motion.npz"), "--cameras", one, "-q"])
        self.assertEqual(r.returncode, 0, r.stderr)  # one camera serves every frame
        three = self.p("three.json")
        json.dump({"cameras": cams["cameras"][:3]}, open(three, "w"))
        self.expect_failure([ply, "--motion", self.p("motion.npz"), "--cameras", three],
                            ["three.json", "cameras", "3 cameras", "(5)"])

    def test_failure_leaves_an_existing_folder_unchanged(self):
        ply = self.human()
        frames = self.p("frames")
        os.mkdir(frames)
        open(os.path.join(frames, "0000.png"), "wb").write(b"old")
        motion_npz(self.p("motion.npz"), nan=True)
        r = run([ply, "--motion", self.p("motion.npz"), "-o", frames])
        self.assertEqual(r.returncode, 1)
        self.assertEqual(os.listdir(frames), ["0000.png"])
        self.assertEqual(open(os.path.join(frames, "0000.png"), "rb").read(), b"old")

    def test_usage_errors(self):
        ply = self.human()
        motion_npz(self.p("motion.npz"), frames=3)
        pose_npz(self.p("pose.npz"))
        self.expect_failure([ply], [], code=2)
        self.expect_failure([ply, "--motion", self.p("motion.npz"), "--pose", self.p("pose.npz")], [], code=2)
        self.expect_failure([ply, "--motion", self.p("motion.npz"), "--fps", "0"], [], code=2)
        self.expect_failure([ply, "--motion", self.p("motion.npz"), "--video", self.p("x.avi")], [], code=2)


if __name__ == "__main__":
    cli_main.main(["BIN", "SMPL2GS"])
