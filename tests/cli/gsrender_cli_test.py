"""CLI tests of the real gsrender binary: outputs decoded by independent readers written here (PNG and
ZIP-compressed EXR in plain numpy/zlib), the orbit conventions seen in the images, cameras.json round trips,
and bad input → exit code, one stderr line, no output.

usage: gsrender_cli_test.py GSRENDER_BINARY SMPL2GS_BINARY [TestCase.test_name ...]
       gsrender_cli_test.py --list   (the cases, one a line: CMake registers each as cli_gsrender_<case>)
"""
import json
import os
import shutil
import struct
import subprocess
import tempfile
import unittest
import zlib

import numpy as np
from plyfile import PlyData

import cli_main

BIN = None
SMPL2GS = None
BLUE = np.array([0.20, 0.55, 0.95])  # smpl2gs --color parts: left arm
RED = np.array([0.95, 0.30, 0.25])   # right arm


def read_bytes(path):
    with open(path, "rb") as f:
        return f.read()


def write_file(path, data):
    with open(path, "wb" if isinstance(data, bytes) else "w") as f:
        f.write(data)


def load_json(path):
    with open(path) as f:
        return json.load(f)


def save_json(path, obj):
    write_file(path, json.dumps(obj))


def run(args, stdin=None):
    return subprocess.run([BIN] + args, input=stdin, capture_output=True, timeout=300)


def read_png(path):
    """8-bit gray / RGB / RGBA PNG → uint8 array (H, W) or (H, W, C)."""
    data = read_bytes(path)
    assert data[:8] == b"\x89PNG\r\n\x1a\n", path
    pos, idat, hdr = 8, b"", None
    while pos < len(data):
        (n,), kind = struct.unpack(">I", data[pos:pos + 4]), data[pos + 4:pos + 8]
        body = data[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            hdr = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    w, h, depth, ctype, _, _, interlace = hdr
    assert depth == 8 and interlace == 0, hdr
    ch = {0: 1, 2: 3, 4: 2, 6: 4}[ctype]
    raw = np.frombuffer(zlib.decompress(idat), np.uint8).reshape(h, 1 + w * ch)
    out = np.zeros((h, w * ch), np.int64)
    prev = np.zeros(w * ch, np.int64)
    for y in range(h):
        f, line = raw[y, 0], raw[y, 1:].astype(np.int64)
        if f == 0:
            cur = line
        elif f == 2:
            cur = (line + prev) & 255
        else:  # Sub, Average, Paeth: sequential
            cur = np.zeros_like(line)
            for i in range(len(line)):
                a = cur[i - ch] if i >= ch else 0
                b = prev[i]
                c = prev[i - ch] if i >= ch else 0
                if f == 1:
                    pred = a
                elif f == 3:
                    pred = (a + b) // 2
                else:
                    p = a + b - c
                    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                    pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                cur[i] = (line[i] + pred) & 255
        out[y] = cur
        prev = cur
    img = out.astype(np.uint8).reshape(h, w, ch)
    return img[:, :, 0] if ch == 1 else img


def read_exr(path):
    """Scanline OpenEXR with FLOAT channels, NO or ZIP compression → {name: float32 (H, W)}."""
    data = read_bytes(path)
    assert data[:4] == b"\x76\x2f\x31\x01", path
    pos, attrs = 8, {}
    while data[pos] != 0:
        end = data.index(b"\0", pos)
        name = data[pos:end].decode()
        tend = data.index(b"\0", end + 1)
        kind = data[end + 1:tend].decode()
        (size,) = struct.unpack("<i", data[tend + 1:tend + 5])
        attrs[name] = (kind, data[tend + 5:tend + 5 + size])
        pos = tend + 5 + size
    pos += 1
    channels, body = [], attrs["channels"][1]
    p = 0
    while body[p] != 0:
        end = body.index(b"\0", p)
        ptype = struct.unpack("<i", body[end + 1:end + 5])[0]
        channels.append((body[p:end].decode(), ptype))
        p = end + 17
    x0, y0, x1, y1 = struct.unpack("<iiii", attrs["dataWindow"][1])
    w, h = x1 - x0 + 1, y1 - y0 + 1
    comp = attrs["compression"][1][0]
    assert comp in (0, 3), "compression %d" % comp  # NO, ZIP (16 lines)
    lines = 1 if comp == 0 else 16
    nchunks = (h + lines - 1) // lines
    offsets = struct.unpack("<%dQ" % nchunks, data[pos:pos + 8 * nchunks])
    out = {n: np.zeros((h, w), np.float32) for n, _ in channels}
    for off in offsets:
        y, size = struct.unpack("<ii", data[off:off + 8])
        chunk = data[off + 8:off + 8 + size]
        nl = min(lines, y1 - y + 1)
        expected = nl * w * 4 * len(channels)
        if comp == 3 and size < expected:
            t = np.frombuffer(zlib.decompress(chunk), np.uint8).astype(np.int64)
            t = (np.cumsum(np.concatenate([[t[0]], t[1:] - 128])) & 255).astype(np.uint8)
            half = (len(t) + 1) // 2
            raw = np.empty_like(t)
            raw[0::2], raw[1::2] = t[:half], t[half:]
            chunk = raw.tobytes()
        rows = np.frombuffer(chunk, "<f4").reshape(nl, len(channels), w)
        for k, (n, ptype) in enumerate(channels):
            assert ptype == 2, "channel %s is not FLOAT" % n
            out[n][y - y0:y - y0 + nl] = rows[:, k]
    return out


def cam_centre(cam):
    m = np.array(cam["world_to_camera"], dtype=np.float64)
    return -m[:3, :3].T @ m[:3, 3]


class Base(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.fixtures = tempfile.TemporaryDirectory()
        cls.ply = os.path.join(cls.fixtures.name, "human.ply")
        r = subprocess.run([SMPL2GS, "-o", cls.ply, "--color", "parts", "-q"], capture_output=True,
                           timeout=300)
        assert r.returncode == 0, r.stderr

    @classmethod
    def tearDownClass(cls):
        cls.fixtures.cleanup()

    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.d = self.tmp.name
        self.out = os.path.join(self.d, "out")

    def tearDown(self):
        self.tmp.cleanup()

    def render(self, *args, out=None):
        r = run([self.ply, "-o", out or self.out, "-q"] + list(args))
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(r.stderr, b"")
        return out or self.out


class Good(Base):
    def test_help_and_version(self):
        r = run(["--help"])
        self.assertEqual(r.returncode, 0)
        for flag in (b"--orbit", b"--elevation", b"--radius", b"--fov", b"--cameras", b"--size", b"--bg",
                     b"--video"):
            self.assertIn(flag, r.stdout)
        self.assertEqual(r.stderr, b"")
        r = run(["--version"])
        self.assertEqual(r.returncode, 0)
        self.assertTrue(r.stdout.startswith(b"gsrender "))

    def test_orbit_outputs(self):
        out = self.render("--orbit", "4", "--width", "48", "--height", "40", "--elevation", "20",
                          "--radius", "3")
        names = ["%04d" % i for i in range(4)]
        suffixes = (".png", "_alpha.png", ".exr", "_depth.exr")
        expected = {"cameras.json"} | {n + s for n in names for s in suffixes}
        self.assertEqual(set(os.listdir(out)), expected)
        self.assertEqual(os.listdir(self.d), ["out"])  # no temporaries
        cams = load_json(os.path.join(out, "cameras.json"))["cameras"]
        self.assertEqual([c["name"] for c in cams], names)
        ply = PlyData.read(self.ply)["vertex"]
        xyz = np.stack([ply["x"], ply["y"], ply["z"]], 1).astype(np.float64)
        look = 0.5 * (xyz.min(0) + xyz.max(0))
        for i, c in enumerate(cams):
            self.assertEqual((c["width"], c["height"]), (48, 40))
            self.assertEqual((c["cx"], c["cy"]), (24.0, 20.0))
            self.assertAlmostEqual(c["fy"], 20 / np.tan(np.radians(20)), places=9)
            self.assertEqual(c["world_to_camera"][3], [0, 0, 0, 1])
            az, el = np.radians(90 * i), np.radians(20)
            want = look + 3 * np.array([np.cos(el) * np.sin(az), np.sin(el), np.cos(el) * np.cos(az)])
            np.testing.assert_allclose(cam_centre(c), want, atol=1e-5)
        for n in names:
            rgb = read_png(os.path.join(out, n + ".png"))
            self.assertEqual(rgb.shape, (40, 48, 3))
            alpha = read_png(os.path.join(out, n + "_alpha.png"))
            self.assertEqual(alpha.shape, (40, 48))
            self.assertEqual(alpha[0, 0], 0)  # corner: background
            self.assertGreater(alpha[20, 24], 200)  # centre: the torso
            exr = read_exr(os.path.join(out, n + ".exr"))
            self.assertEqual(sorted(exr), ["B", "G", "R"])
            self.assertEqual(exr["R"].shape, (40, 48))
            # The PNG is the EXR's values clamped and quantised (no transfer curve by default).
            lin = np.stack([exr["R"], exr["G"], exr["B"]], 2)
            self.assertLessEqual(np.abs(np.clip(lin, 0, 1) * 255 - rgb).max(), 0.5 + 1e-3)
            depth = read_exr(os.path.join(out, n + "_depth.exr"))
            self.assertEqual(sorted(depth), ["D", "Z"])
            z = depth["Z"]
            self.assertEqual(z[0, 0], 0)
            self.assertTrue(2.6 < z[20, 24] < 3.0, z[20, 24])  # radius 3, the body's surface in front
            a = alpha / 255.0
            np.testing.assert_allclose(depth["D"], z * a, atol=0.02 * 3 + 1e-3)  # D = ED · alpha

    def test_rerender_from_cameras_json_is_identical(self):
        a = self.render("--orbit", "3", "--width", "40", "--height", "32", "--bg", "0.2,0.4,0.6")
        b = self.render("--cameras", os.path.join(a, "cameras.json"), "--bg", "0.2,0.4,0.6",
                        out=os.path.join(self.d, "b"))
        self.assertEqual(sorted(os.listdir(a)), sorted(os.listdir(b)))
        for n in os.listdir(a):
            self.assertEqual(read_bytes(os.path.join(a, n)), read_bytes(os.path.join(b, n)), n)

    def test_white_background_is_white(self):
        out = self.render("--orbit", "1", "--size", "48", "--bg", "1,1,1")
        rgb = read_png(os.path.join(out, "0000.png"))
        alpha = read_png(os.path.join(out, "0000_alpha.png"))
        empty = alpha == 0
        self.assertGreater(empty.mean(), 0.5)  # most of a 40° view of a 1.7 m body at 4 m is empty
        self.assertTrue(np.all(rgb[empty] == 255))
        self.assertTrue(np.all(rgb[:3, :3] == 255))
        self.assertLess(rgb[alpha > 250].mean(), 250)  # the body is not white

    def arm_band_means(self, png, alpha_png):
        rgb = read_png(png).astype(np.float64) / 255
        alpha = read_png(alpha_png)
        # The T-pose arms make the widest silhouette row; average a band around it, body pixels only.
        row = int(np.argmax((alpha > 128).sum(1)))
        band = slice(max(0, row - 2), row + 3)
        w = rgb.shape[1]
        halves = []
        for cols in (slice(0, w // 2), slice(w // 2, w)):
            m = alpha[band, cols] > 128
            self.assertGreater(m.sum(), 5)
            halves.append(rgb[band, cols][m].mean(0))
        return halves

    def test_left_arm_on_image_right_in_front_view(self):
        out = self.render("--orbit", "2", "--size", "96", "--elevation", "0", "--bg", "1,1,1")
        left, right = self.arm_band_means(os.path.join(out, "0000.png"), os.path.join(out, "0000_alpha.png"))
        # Front view: facing the body, its left arm (blue, +X) is on the image's right.
        self.assertGreater(right[2] - right[0], 0.3, (left, right))
        self.assertGreater(left[0] - left[2], 0.3, (left, right))
        self.assertLess(np.abs(right - BLUE).max(), 0.25, right)
        self.assertLess(np.abs(left - RED).max(), 0.25, left)
        # From behind (azimuth 180°) it is the other way round.
        left, right = self.arm_band_means(os.path.join(out, "0001.png"), os.path.join(out, "0001_alpha.png"))
        self.assertGreater(left[2] - left[0], 0.3, (left, right))
        self.assertGreater(right[0] - right[2], 0.3, (left, right))

    def test_video_and_toggles(self):
        video = os.path.join(self.d, "turn.mp4")
        out = self.render("--orbit", "6", "--size", "32", "--video", video, "--fps", "12", "--no-exr")
        data = read_bytes(video)
        self.assertGreater(len(data), 200)
        self.assertEqual(data[4:8], b"ftyp")  # an ISO-BMFF (MP4) file
        self.assertEqual(len(os.listdir(out)), 1 + 6 * 2)
        self.assertFalse(any(n.endswith(".exr") for n in os.listdir(out)))
        self.assertEqual(sorted(os.listdir(self.d)), ["out", "turn.mp4"])

    def test_stdin_existing_folder_and_camera_names(self):
        os.makedirs(self.out)
        write_file(os.path.join(self.out, "keep.txt"), "x")
        cams = load_json(os.path.join(self.render("--orbit", "2", "--size", "24"), "cameras.json"))
        cams["cameras"][0]["name"], cams["cameras"][1]["name"] = "front", "back"
        cams_path = os.path.join(self.d, "named.json")
        save_json(cams_path, cams)
        with open(self.ply, "rb") as f:
            r = run(["-", "-o", self.out, "--cameras", cams_path, "-q"], stdin=f.read())
        self.assertEqual(r.returncode, 0, r.stderr)
        names = set(os.listdir(self.out))
        self.assertIn("keep.txt", names)
        self.assertIn("front.png", names)
        self.assertIn("back_depth.exr", names)
        self.assertFalse(any(n.startswith(".") for n in names), names)
        written = load_json(os.path.join(self.out, "cameras.json"))["cameras"]
        self.assertEqual([c["name"] for c in written], ["front", "back"])
        # Names that are not safe file names fall back to the index, for every view.
        cams["cameras"][1]["name"] = "../evil"
        save_json(cams_path, cams)
        other = self.render("--cameras", cams_path, out=os.path.join(self.d, "idx"))
        self.assertEqual(sorted(n for n in os.listdir(other) if n.endswith(".png") and "_" not in n),
                         ["0000.png", "0001.png"])


class Bad(Base):
    def fails(self, args, code, *needles, ply=True):
        before = sorted(os.listdir(self.d))
        r = run(([self.ply] if ply else []) + args + ([] if "-o" in args else ["-o", self.out]))
        self.assertEqual(r.returncode, code, r.stderr)
        err = r.stderr.decode()
        self.assertEqual(err.count("\n"), 1, err)
        self.assertTrue(err.startswith("gsrender: "), err)
        for n in needles:
            self.assertIn(n, err)
        self.assertFalse(os.path.exists(self.out))
        self.assertEqual(sorted(os.listdir(self.d)), before)  # nothing new, no temporaries
        return err

    def test_usage_errors_exit_2(self):
        self.fails(["--size", "0"], 2, "--size")
        self.fails(["--size", "20000"], 2, "--size")
        self.fails(["--width", "0"], 2, "--width")
        self.fails(["--orbit", "0"], 2, "--orbit")
        self.fails(["--elevation", "95"], 2, "--elevation")
        self.fails(["--radius", "-1"], 2, "--radius")
        self.fails(["--fov", "180"], 2, "--fov")
        self.fails(["--bg", "2,0,0"], 2, "--bg")
        self.fails(["--bg", "1,1"], 2, "--bg")
        self.fails(["--video", os.path.join(self.d, "v.avi")], 2, "--video")
        self.fails(["--cameras", "c.json", "--orbit", "3"], 2, "--orbit")
        self.fails(["--size", "8", "--width", "9"], 2)
        self.fails(["--no-such-flag"], 2)
        r = run([self.ply])  # no -o
        self.assertEqual(r.returncode, 2)

    def test_missing_ply(self):
        self.fails([os.path.join(self.d, "absent.ply")], 1, "absent.ply", "cannot open", ply=False)

    def test_truncated_ply(self):
        data = read_bytes(self.ply)
        bad = os.path.join(self.d, "cut.ply")
        write_file(bad, data[: len(data) // 2])
        self.fails([bad], 1, bad, ply=False)

    def test_nan_ply(self):
        ply = PlyData.read(self.ply)
        ply["vertex"]["x"][7] = np.nan
        bad = os.path.join(self.d, "nan.ply")
        ply.write(bad)
        self.fails([bad], 1, bad, "'x'", ply=False)

    def test_bad_cameras_json(self):
        path = os.path.join(self.d, "cams.json")
        good = {"name": "a", "width": 16, "height": 16, "fx": 20, "fy": 20, "cx": 8, "cy": 8,
                "world_to_camera": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 3], [0, 0, 0, 1]]}
        save_json(path, {"camera": [good]})
        self.fails(["--cameras", path], 1, path + ": cameras is missing")
        skew = dict(good, world_to_camera=[[1, 0.1, 0, 0], [0, 1, 0, 0], [0, 0, 1, 3], [0, 0, 0, 1]])
        save_json(path, {"cameras": [good, skew]})
        self.fails(["--cameras", path], 1, path + ": cameras[1].world_to_camera rotation is not orthonormal")
        save_json(path, {"cameras": [dict(good, fx=-3)]})
        self.fails(["--cameras", path], 1, path + ": cameras[0].fx must be a positive finite number")
        save_json(path, {"cameras": [dict(good, width=0)]})
        self.fails(["--cameras", path], 1, "cameras[0].width must be an integer in [1, 16384]")
        write_file(path, '{"cameras": [')
        self.fails(["--cameras", path], 1, path + ": invalid JSON")
        self.fails(["--cameras", os.path.join(self.d, "none.json")], 1, "none.json", "cannot open")

    def test_failed_publish_leaves_existing_folder_as_it_was(self):
        # An existing folder with the user's files, an earlier view, and a sub-folder where an output must go:
        # the run fails and the folder is byte for byte what it was (no view, no cameras.json, no stage).
        os.makedirs(os.path.join(self.out, "0001.png"))
        write_file(os.path.join(self.out, "0001.png", "mine.txt"), "mine")
        write_file(os.path.join(self.out, "keep.txt"), "x")
        write_file(os.path.join(self.out, "0000.png"), "old view")

        def snapshot():
            out = {}
            for root, _, files in os.walk(self.out):
                for f in files:
                    with open(os.path.join(root, f), "rb") as fh:
                        out[os.path.relpath(os.path.join(root, f), self.out)] = fh.read()
            return out, sorted(os.listdir(self.out))

        before = snapshot()
        r = run([self.ply, "-o", self.out, "--orbit", "2", "--size", "24"])
        self.assertEqual(r.returncode, 1, r.stderr)
        err = r.stderr.decode().splitlines()[-1]  # after the progress line
        self.assertTrue(err.startswith("gsrender: "), err)
        self.assertIn("0001.png", err)
        self.assertIn("is a folder", err)
        self.assertEqual(snapshot(), before)

    def test_unwritable_output(self):
        blocker = os.path.join(self.d, "file")
        write_file(blocker, "")
        self.out = os.path.join(blocker, "out")
        self.fails([], 1, blocker)
        r = run([self.ply, "-o", blocker])
        self.assertEqual(r.returncode, 1)
        self.assertIn("not a folder", r.stderr.decode())
        self.assertEqual(os.path.getsize(blocker), 0)
        self.out = os.path.join(self.d, "out")
        self.fails(["--video", os.path.join(self.d, "no", "v.mp4")], 1, "v.mp4")


if __name__ == "__main__":
    cli_main.main(["BIN", "SMPL2GS"])
