"""CLI tests of the real smpl2gs binary: good input read back by plyfile, bad input → exit code, one stderr
line naming the file and field, and no output file.

usage: smpl2gs_cli_test.py SMPL2GS_BINARY [TestCase.test_name ...]
       smpl2gs_cli_test.py --list   (the cases, one a line: CMake registers each as cli_smpl2gs_<case>)
"""
import io
import os
import subprocess
import tempfile
import unittest

import numpy as np
from plyfile import PlyData

import cli_main

BIN = None
INRIA = ["x", "y", "z", "nx", "ny", "nz", "f_dc_0", "f_dc_1", "f_dc_2"]
TAIL = ["opacity", "scale_0", "scale_1", "scale_2", "rot_0", "rot_1", "rot_2", "rot_3"]


def run(args, stdin=None, env=None):
    e = dict(os.environ)
    if env:
        e.update(env)
    return subprocess.run([BIN] + args, input=stdin, capture_output=True, env=e, timeout=120)


def pose_npz(path, n=2, width=72, nan=False, seed=0):
    rng = np.random.default_rng(seed)
    poses = (rng.normal(0, 0.3, (n, width))).astype(np.float32)
    if nan:
        poses[0, 5] = np.nan
    np.savez(path, poses=poses, betas=np.zeros((n, 10), np.float32), trans=np.zeros((n, 3), np.float32),
             text=np.array("a person raises both arms"))


class Good(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.d = self.tmp.name

    def tearDown(self):
        self.tmp.cleanup()

    def test_help_and_version(self):
        r = run(["--help"])
        self.assertEqual(r.returncode, 0)
        self.assertIn(b"--mode", r.stdout)
        self.assertIn(b"--mesh-out", r.stdout)
        self.assertEqual(r.stderr, b"")
        r = run(["--version"])
        self.assertEqual(r.returncode, 0)
        self.assertTrue(r.stdout.startswith(b"smpl2gs "))

    def test_rest_pose_vertex_mode_is_inria_layout(self):
        out = os.path.join(self.d, "human.ply")
        r = run(["-o", out, "-q"])
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(r.stderr, b"")
        ply = PlyData.read(out)
        self.assertEqual(ply.header.split("\n")[1], "format binary_little_endian 1.0")
        v = ply["vertex"]
        names = [p.name for p in v.properties]
        self.assertEqual(names[:9], INRIA)
        self.assertEqual(names[9:17], TAIL)
        self.assertEqual(names[17:], ["part", "bind_face", "bind_b0", "bind_b1", "bind_offset"])
        self.assertGreater(v.count, 5000)
        # Centred on the mesh mean (seed 000), random colours in [0, 1), opacity 0.1.
        xyz = np.stack([v["x"], v["y"], v["z"]], 1)
        self.assertLess(np.abs(xyz.mean(0)).max(), 1e-4)
        rgb = 0.5 + 0.28209479177387814 * np.stack([v["f_dc_0"], v["f_dc_1"], v["f_dc_2"]], 1)
        self.assertGreaterEqual(rgb.min(), 0.0)
        self.assertLess(rgb.max(), 1.0)
        self.assertAlmostEqual(float(rgb.mean()), 0.5, delta=0.02)
        np.testing.assert_allclose(1 / (1 + np.exp(-v["opacity"])), 0.1, rtol=1e-5)
        q = np.stack([v["rot_0"], v["rot_1"], v["rot_2"], v["rot_3"]], 1)
        np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-5)
        self.assertEqual(set(np.unique(v["part"])), set(range(6)))

    def test_surface_mode_with_pose_index_and_mesh(self):
        pose = os.path.join(self.d, "pose.npz")
        pose_npz(pose, n=3)
        out, mesh = os.path.join(self.d, "h.ply"), os.path.join(self.d, "body.ply")
        r = run([pose, "--index", "2", "--mode", "surface", "--count", "5000", "--color", "parts",
                 "--sh-degree", "2", "--mesh-out", mesh, "-o", out])
        self.assertEqual(r.returncode, 0, r.stderr)
        v = PlyData.read(out)["vertex"]
        self.assertEqual(v.count, 5000)
        self.assertEqual(sum(p.name.startswith("f_rest_") for p in v.properties), 24)
        b0, b1 = np.asarray(v["bind_b0"]), np.asarray(v["bind_b1"])
        self.assertTrue(np.all(b0 >= 0) and np.all(b1 >= 0) and np.all(b0 + b1 <= 1 + 1e-6))
        m = PlyData.read(mesh)
        self.assertEqual(len(m["face"]), len(m["face"]["vertex_indices"]))
        self.assertGreater(m["vertex"].count, 5000)
        # Gaussians lie on the written mesh: each one equals its barycentric combination of the face.
        mv = np.stack([m["vertex"]["x"], m["vertex"]["y"], m["vertex"]["z"]], 1).astype(np.float64)
        faces = np.stack(m["face"]["vertex_indices"])
        f = faces[np.asarray(v["bind_face"])]
        p = b0[:, None] * mv[f[:, 0]] + b1[:, None] * mv[f[:, 1]] + (1 - b0 - b1)[:, None] * mv[f[:, 2]]
        xyz = np.stack([v["x"], v["y"], v["z"]], 1)
        self.assertLess(np.abs(p - xyz).max(), 1e-5)
        header = PlyData.read(out).comments
        self.assertTrue(any(c.startswith("text a person raises both arms") for c in header), header)

    def test_pipes_stdin_to_stdout(self):
        pose = os.path.join(self.d, "pose.npz")
        pose_npz(pose, n=1, width=156)
        with open(pose, "rb") as f:
            r = run(["-", "-o", "-", "--mode", "surface", "--count", "1000"], stdin=f.read())
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(PlyData.read(io.BytesIO(r.stdout))["vertex"].count, 1000)

    def test_seed_reproducible(self):
        a, b, c = (os.path.join(self.d, n) for n in ("a.ply", "b.ply", "c.ply"))
        for path, seed in ((a, "3"), (b, "3"), (c, "4")):
            self.assertEqual(run(["--mode", "surface", "--count", "2000", "--seed", seed, "-o", path]).returncode, 0)
        read = lambda p: open(p, "rb").read()
        self.assertEqual(read(a), read(b))
        self.assertNotEqual(read(a), read(c))


class Bad(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.d = self.tmp.name
        self.out = os.path.join(self.d, "out.ply")

    def tearDown(self):
        self.tmp.cleanup()

    def fails(self, args, code, *needles, stdin=None, env=None):
        r = run(args + ["-o", self.out] if "-o" not in args else args, stdin=stdin, env=env)
        self.assertEqual(r.returncode, code, r.stderr)
        err = r.stderr.decode()
        self.assertEqual(err.count("\n"), 1, err)
        self.assertTrue(err.startswith("smpl2gs: "), err)
        for n in needles:
            self.assertIn(n, err)
        self.assertFalse(os.path.exists(self.out))
        self.assertEqual(os.listdir(self.d), [f for f in os.listdir(self.d) if not f.startswith(".")])
        return err

    def test_usage_errors_exit_2(self):
        self.fails(["--mode", "cubes"], 2, "--mode")
        self.fails(["--sh-degree", "7"], 2, "--sh-degree")
        self.fails(["--no-such-flag"], 2)
        self.fails(["--mode", "surface", "--count", "0"], 2, "--count")

    def test_truncated_npz(self):
        pose = os.path.join(self.d, "pose.npz")
        pose_npz(pose)
        data = open(pose, "rb").read()
        open(pose, "wb").write(data[: len(data) // 2])
        self.fails([pose], 1, pose)

    def test_wrong_shape(self):
        pose = os.path.join(self.d, "pose.npz")
        np.savez(pose, poses=np.zeros((3, 69), np.float32))
        self.fails([pose], 1, pose + ": key 'poses' has shape (3,69), expected (N,72) or (N,156)")

    def test_nan_pose(self):
        pose = os.path.join(self.d, "pose.npz")
        pose_npz(pose, nan=True)
        self.fails([pose], 1, pose, "key 'poses'")

    def test_index_out_of_range(self):
        pose = os.path.join(self.d, "pose.npz")
        pose_npz(pose, n=2)
        self.fails([pose, "--index", "2"], 1, "--index 2", "2 pose(s)")

    def test_missing_body_model(self):
        self.fails(["--body", os.path.join(self.d, "nope.npz")], 1, "nope.npz", "body model not found")
        self.fails([], 1, "GH_BODY_MODEL", env={"GH_BODY_MODEL": os.path.join(self.d, "gone.npz")})

    def test_body_model_with_wrong_key(self):
        body = os.path.join(self.d, "body.npz")
        np.savez(body, v_template=np.zeros((10, 3)), f=np.zeros((2, 3), np.int32))
        self.fails(["--body", body], 1, body, "key 'kintree_table' is missing")

    def test_unwritable_output(self):
        self.out = os.path.join(self.d, "missing_dir", "out.ply")
        self.fails(["-o", self.out], 1, "missing_dir")
        blocker = os.path.join(self.d, "file")
        open(blocker, "w").close()
        self.out = os.path.join(blocker, "out.ply")
        self.fails(["-o", self.out], 1, "out.ply")

    def test_missing_pose_file(self):
        self.fails([os.path.join(self.d, "absent.npz")], 1, "absent.npz", "cannot open")


if __name__ == "__main__":
    cli_main.main(["BIN"])
