"""CLI tests of the real gsview binary: the headless (OSMesa) PNG against gsrender's PNG of the same camera, a
seq.npz frame against gsrender of the moved Gaussians, part colours, the mesh overlay, the window under Xvfb
(its screenshot read back from the X server) against the headless image, and bad input / no display → exit
code and one stderr line.

Tolerance for "the same image": mean |a − b| ≤ 0.25 and max ≤ 2 in 8-bit levels per channel (both paths upload
the rasteriser's bytes to a texture sampled texel for texel, so they agree exactly under Mesa; the margin is for
a GL that filters or dithers).

usage: gsview_cli_test.py GSVIEW_BINARY GSRENDER_BINARY SMPL2GS_BINARY [TestCase.test_name ...]
       gsview_cli_test.py --list   (the cases, one a line: CMake registers each as cli_gsview_<case>)
"""
import os
import shutil
import subprocess
import tempfile
import unittest

import numpy as np
from plyfile import PlyData

import cli_main
from gsrender_cli_test import read_png

BIN = None
GSRENDER = None
SMPL2GS = None
MEAN_TOL, MAX_TOL = 0.25, 2  # 8-bit levels
NO_DISPLAY = "gsview: cannot open a window (no display); use --headless -o view.png"


def run(args, env=None, timeout=300):
    return subprocess.run([BIN] + args, capture_output=True, timeout=timeout, env=env)


def env_without_display():
    env = dict(os.environ)
    for k in ("DISPLAY", "WAYLAND_DISPLAY"):
        env.pop(k, None)
    return env


class Base(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.fixtures = tempfile.TemporaryDirectory()
        cls.ply = os.path.join(cls.fixtures.name, "human.ply")
        cls.random_ply = os.path.join(cls.fixtures.name, "random.ply")
        for path, colour in ((cls.ply, "parts"), (cls.random_ply, "random")):
            r = subprocess.run([SMPL2GS, "-o", path, "--color", colour, "-q"], capture_output=True, timeout=300)
            assert r.returncode == 0, r.stderr

    @classmethod
    def tearDownClass(cls):
        cls.fixtures.cleanup()

    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.d = self.tmp.name

    def tearDown(self):
        self.tmp.cleanup()

    def p(self, name):
        return os.path.join(self.d, name)

    def headless(self, ply, out, *args):
        r = run([ply, "--headless", "-o", out, "-q"] + list(args))
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(r.stderr, b"")
        return read_png(out).astype(np.int64)

    def gsrender(self, ply, *args):
        out = self.p("gsrender")
        shutil.rmtree(out, ignore_errors=True)
        r = subprocess.run([GSRENDER, ply, "-o", out, "-q", "--no-exr"] + list(args), capture_output=True,
                           timeout=300)
        self.assertEqual(r.returncode, 0, r.stderr)
        return out

    def assertSameImage(self, a, b):
        self.assertEqual(a.shape, b.shape)
        diff = np.abs(a - b)
        self.assertLessEqual(diff.mean(), MEAN_TOL, "mean abs diff %.3f" % diff.mean())
        self.assertLessEqual(diff.max(), MAX_TOL, "max abs diff %d" % diff.max())

    def fails(self, args, code, *needles, env=None):
        r = run(args, env=env)
        self.assertEqual(r.returncode, code, r.stderr)
        lines = r.stderr.decode().splitlines()
        self.assertEqual(len(lines), 1, lines)
        self.assertTrue(lines[0].startswith("gsview: "), lines[0])
        for n in needles:
            self.assertIn(n, lines[0])
        return lines[0]


class Good(Base):
    def test_help_and_version(self):
        r = run(["--help"])
        self.assertEqual(r.returncode, 0)
        for flag in (b"--headless", b"--seq", b"--motion", b"--pose", b"--azimuth", b"--elevation", b"--radius",
                     b"--fov", b"--bg", b"--size", b"--benchmark", b"--screenshot", b"--exit-after"):
            self.assertIn(flag, r.stdout)
        self.assertEqual(r.stderr, b"")
        r = run(["--version"])
        self.assertEqual(r.returncode, 0)
        self.assertTrue(r.stdout.startswith(b"gsview "))

    def test_headless_matches_gsrender(self):
        # gsrender --orbit 8 view 0001 is azimuth 45°; a non-square image checks rows and columns.
        cam = ["--elevation", "20", "--radius", "3.5", "--fov", "50", "--width", "96", "--height", "80",
               "--bg", "0.2,0.3,0.4"]
        ours = self.headless(self.ply, self.p("view.png"), "--azimuth", "45", *cam)
        ref = read_png(os.path.join(self.gsrender(self.ply, "--orbit", "8", *cam), "0001.png")).astype(np.int64)
        self.assertSameImage(ours, ref)
        self.assertGreater((ref != ref[0, 0]).any(2).mean(), 0.05)  # the body is in view, not a flat image

    def test_seq_frame_matches_gsrender_of_the_moved_gaussians(self):
        ply = PlyData.read(self.ply)
        v = ply["vertex"]
        means = np.stack([v["x"], v["y"], v["z"]], 1).astype(np.float32)
        rots = np.stack([v["rot_%d" % k] for k in range(4)], 1).astype(np.float32)
        rots /= np.linalg.norm(rots, axis=1, keepdims=True)
        shift = np.array([0.3, 0.1, 0.0], np.float32)
        np.savez(self.p("seq.npz"), means=np.stack([means, means + shift]), rotations=np.stack([rots, rots]),
                 fps=np.array(30, np.float32))
        moved = PlyData.read(self.ply)
        for k, c in enumerate("xyz"):
            moved["vertex"][c] = means[:, k] + shift[k]
        moved.write(self.p("moved.ply"))
        look = 0.5 * (means.min(0) + means.max(0))  # gsview looks at the first frame's centre
        ours = self.headless(self.ply, self.p("f1.png"), "--seq", self.p("seq.npz"), "--frame", "1",
                             "--size", "64")
        ref_dir = self.gsrender(self.p("moved.ply"), "--orbit", "1", "--size", "64", "--look-at",
                                ",".join("%.9g" % x for x in look))
        self.assertSameImage(ours, read_png(os.path.join(ref_dir, "0000.png")).astype(np.int64))
        frame0 = self.headless(self.ply, self.p("f0.png"), "--seq", self.p("seq.npz"), "--size", "64")
        self.assertGreater(np.abs(frame0 - ours).max(), 50)  # frame 1 really moved

    def test_part_colours(self):
        # --parts repaints the random-coloured PLY in smpl2gs's part colours: the --color parts image.
        ours = self.headless(self.random_ply, self.p("parts.png"), "--parts", "--size", "64")
        ref = self.headless(self.ply, self.p("ref.png"), "--size", "64")
        self.assertSameImage(ours, ref)
        plain = self.headless(self.random_ply, self.p("plain.png"), "--size", "64")
        self.assertGreater(np.abs(plain - ref).mean(), 1)

    def test_mesh_overlay(self):
        plain = self.headless(self.ply, self.p("plain.png"), "--size", "96")
        mesh = self.headless(self.ply, self.p("mesh.png"), "--size", "96", "--mesh")
        changed = (mesh != plain).any(2)
        body = (plain != 0).any(2)
        self.assertGreater(changed.sum(), 0.2 * body.sum())  # wire lines over the body
        self.assertTrue(np.all(mesh[changed] >= plain[changed]))  # white lines only brighten
        self.assertFalse(changed[:, :15].any() or changed[:, -15:].any())  # nothing beside the body

    def test_benchmark_headless(self):
        r = run([self.ply, "--headless", "--benchmark", "3", "--size", "64", "-q"])
        self.assertEqual(r.returncode, 0, r.stderr)
        out = r.stdout.decode()
        self.assertIn("3 frames at 64x64", out)
        self.assertIn("FPS", out)


class Window(Base):
    def test_window_screenshot_matches_headless(self):
        xvfb = shutil.which("xvfb-run")
        if xvfb is None:
            self.skipTest("xvfb-run is not installed: the windowed path is not checked")
        args = ["--size", "128", "--azimuth", "-30", "--elevation", "5"]
        shot = self.p("window.png")
        r = subprocess.run([xvfb, "-a", "-s", "-screen 0 640x480x24", BIN, self.ply, "--screenshot", shot,
                            "--exit-after", "3", "-q"] + args, capture_output=True, timeout=300)
        self.assertEqual(r.returncode, 0, r.stderr)
        ours = read_png(shot).astype(np.int64)
        self.assertEqual(ours.shape, (128, 128, 3))
        self.assertSameImage(ours, self.headless(self.ply, self.p("headless.png"), *args))


class Bad(Base):
    def test_no_display_without_headless(self):
        line = self.fails([self.ply], 1, env=env_without_display())
        self.assertEqual(line, NO_DISPLAY)

    def test_bad_ply(self):
        with open(self.p("bad.ply"), "wb") as f:
            f.write(b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nend_header\n")
        self.fails([self.p("bad.ply"), "--headless", "-o", self.p("v.png")], 1, "bad.ply")
        self.assertFalse(os.path.exists(self.p("v.png")))
        self.fails([self.p("missing.ply"), "--headless", "-o", self.p("v.png")], 1, "missing.ply")
        # The window path reads the PLY before it opens a window: the PLY's error, not the display's.
        self.fails([self.p("bad.ply")], 1, "bad.ply", env=env_without_display())

    def test_bad_seq(self):
        np.savez(self.p("seq.npz"), means=np.zeros((2, 5, 3), np.float32), rotations=np.zeros((2, 5, 4)))
        self.fails([self.ply, "--seq", self.p("seq.npz"), "--headless", "-o", self.p("v.png")], 1, "seq.npz",
                   "'means'", "(2,5,3)")

    def test_usage_errors(self):
        out = ["-o", self.p("v.png")]
        self.fails([self.ply, "--headless"], 2, "-o")
        self.fails([self.ply] + out, 2, "--headless")
        self.fails([self.ply, "--headless", "-o", self.p("v.jpg")], 2, ".png")
        self.fails([self.ply, "--headless", "--seq", "a.npz", "--pose", "b.npz"] + out, 2)
        self.fails([self.ply, "--headless", "--fov", "0"] + out, 2, "--fov")
        self.fails([self.ply, "--headless", "--screenshot", self.p("s.png")] + out, 2, "--screenshot")
        self.fails([self.ply, "--headless", "--frame", "1"] + out, 2, "--frame")


if __name__ == "__main__":
    cli_main.main(["BIN", "GSRENDER", "SMPL2GS"])
