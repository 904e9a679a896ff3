"""CLI tests of the real mesh2gs binary: OBJ / PLY / OFF / STL meshes in, a standard INRIA 3DGS PLY out read
back by plyfile (the independent reader), colours from the mesh; bad input → exit 1 with one stderr line
naming the file and no output file; usage errors → exit 2.

usage: mesh2gs_cli_test.py MESH2GS_BINARY [TestCase.test_name ...]
       mesh2gs_cli_test.py --list   (the cases, one a line: CMake registers each as cli_mesh2gs_<case>)
"""
import io
import os
import struct
import subprocess
import tempfile
import unittest

import numpy as np
from plyfile import PlyData

import cli_main

BIN = None
C0 = 0.28209479177387814
INRIA = ["x", "y", "z", "nx", "ny", "nz", "f_dc_0", "f_dc_1", "f_dc_2", "opacity", "scale_0", "scale_1",
         "scale_2", "rot_0", "rot_1", "rot_2", "rot_3"]

# A tetrahedron with corners 0..3, outward faces; its vertices' colours (red, green, blue, white).
TET_V = np.array([(0, 0, 0), (0.2, 0, 0), (0, 0.3, 0), (0, 0, 0.1)], float) + (1.0, 2.0, 3.0)
TET_F = np.array([(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)])
TET_C = np.array([(255, 0, 0), (0, 255, 0), (0, 0, 255), (255, 255, 255)], np.uint8)


def tet_area():
    v = TET_V[TET_F]
    return 0.5 * np.linalg.norm(np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]), axis=1).sum()


def write_obj(path, colors=False):
    with open(path, "w") as f:
        for p, c in zip(TET_V, TET_C):
            f.write("v %r %r %r" % tuple(map(float, p)) + (" %g %g %g" % tuple(c / 255.0) if colors else "") + "\n")
        for t in TET_F:
            f.write("f %d %d %d\n" % tuple(t + 1))


def write_off(path):
    with open(path, "w") as f:
        f.write("OFF\n4 4 0\n")
        for p in TET_V:
            f.write("%r %r %r\n" % tuple(map(float, p)))
        for t in TET_F:
            f.write("3 %d %d %d\n" % tuple(t))


def write_stl(path):
    """Binary STL."""
    with open(path, "wb") as f:
        f.write(b"\0" * 80 + struct.pack("<I", len(TET_F)))
        for t in TET_F:
            a, b, c = TET_V[t]
            n = np.cross(b - a, c - a)
            f.write(struct.pack("<12fH", *(n / np.linalg.norm(n)), *a, *b, *c, 0))


def write_ply(path, vertex_colors=True, face_colors=False, verts=TET_V):
    """Binary little-endian PLY with optional per-vertex or per-face uchar colours."""
    vprops = "property float x\nproperty float y\nproperty float z\n"
    if vertex_colors:
        vprops += "property uchar red\nproperty uchar green\nproperty uchar blue\n"
    fprops = "property list uchar int vertex_indices\n"
    if face_colors:
        fprops += "property uchar red\nproperty uchar green\nproperty uchar blue\n"
    header = ("ply\nformat binary_little_endian 1.0\nelement vertex 4\n%selement face 4\n%send_header\n"
              % (vprops, fprops))
    with open(path, "wb") as f:
        f.write(header.encode())
        for p, c in zip(verts, TET_C):
            f.write(struct.pack("<3f", *p) + (bytes(c) if vertex_colors else b""))
        for i, t in enumerate(TET_F):
            f.write(struct.pack("<B3i", 3, *t) + (bytes(TET_C[i]) if face_colors else b""))


def run(args):
    return subprocess.run([BIN] + args, capture_output=True, timeout=120)


def rgb_of(v):
    return 0.5 + C0 * np.stack([v["f_dc_0"], v["f_dc_1"], v["f_dc_2"]], 1)


class Good(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.d = self.tmp.name

    def tearDown(self):
        self.tmp.cleanup()

    def path(self, name):
        return os.path.join(self.d, name)

    def test_help_and_version(self):
        r = run(["--help"])
        self.assertEqual(r.returncode, 0)
        for opt in (b"--count", b"--opacity", b"--flatness", b"--sh-degree", b"--color", b"--seed",
                    b"--no-center", b"--scale"):
            self.assertIn(opt, r.stdout)
        self.assertEqual(r.stderr, b"")
        r = run(["--version"])
        self.assertEqual(r.returncode, 0)
        self.assertTrue(r.stdout.startswith(b"mesh2gs "))

    def test_every_format_gives_an_inria_ply(self):
        plain_ply = lambda path: write_ply(path, vertex_colors=False)
        meshes = {"tet.obj": write_obj, "tet.off": write_off, "tet.stl": write_stl, "tet.ply": plain_ply}
        for name, write in meshes.items():
            mesh, out = self.path(name), self.path(name + ".gs.ply")
            write(mesh)
            r = run([mesh, "-o", out, "--count", "700", "-q"])
            self.assertEqual(r.returncode, 0, (name, r.stderr))
            self.assertEqual(r.stderr, b"")
            ply = PlyData.read(out)
            self.assertEqual(ply.header.split("\n")[1], "format binary_little_endian 1.0")
            v = ply["vertex"]
            self.assertEqual([p.name for p in v.properties], INRIA, name)
            self.assertEqual(v.count, 700, name)
            # Centred on the mesh's bounding-box centre, all on the tetrahedron's surface (inside its box).
            xyz = np.stack([v["x"], v["y"], v["z"]], 1)
            centre = 0.5 * (TET_V.min(0) + TET_V.max(0))
            self.assertTrue(np.all(xyz >= TET_V.min(0) - centre - 1e-6), name)
            self.assertTrue(np.all(xyz <= TET_V.max(0) - centre + 1e-6), name)
            self.assertIn("mesh " + mesh, ply.comments)
            self.assertIn("colors constant 0.6 0.6 0.6", ply.comments, name)  # no colours in these files
            np.testing.assert_allclose(rgb_of(v), 0.6, atol=1e-6)
            c = [x for x in ply.comments if x.startswith("center ")][0].split()
            np.testing.assert_allclose([float(t) for t in c[1:4]], centre, atol=1e-6)
            np.testing.assert_allclose(1 / (1 + np.exp(-v["opacity"])), 0.9, rtol=1e-5)
            q = np.stack([v["rot_0"], v["rot_1"], v["rot_2"], v["rot_3"]], 1)
            np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-5)
            self.assertTrue(np.all(np.isfinite(np.stack([v["scale_0"], v["scale_2"]]))))

    def test_vertex_colours_face_colours_and_the_constant(self):
        mesh, out = self.path("vc.ply"), self.path("o.ply")
        write_ply(mesh)
        self.assertEqual(run([mesh, "-o", out, "--count", "4000"]).returncode, 0)
        ply = PlyData.read(out)
        self.assertIn("colors vertex", ply.comments)
        rgb = rgb_of(ply["vertex"])
        self.assertGreaterEqual(rgb.min(), -1e-6)
        self.assertLessEqual(rgb.max(), 1 + 1e-6)
        # Interpolated, not copied: most samples are a mix of corner colours.
        self.assertGreater(len(np.unique(np.round(rgb, 3), axis=0)), 1000)
        # The same colours from an OBJ's `v x y z r g b`.
        obj = self.path("vc.obj")
        write_obj(obj, colors=True)
        self.assertEqual(run([obj, "-o", out, "--count", "4000"]).returncode, 0)
        np.testing.assert_allclose(rgb_of(PlyData.read(out)["vertex"]), rgb, atol=1e-5)

        write_ply(mesh, vertex_colors=False, face_colors=True)
        self.assertEqual(run([mesh, "-o", out, "--count", "1000"]).returncode, 0)
        ply = PlyData.read(out)
        self.assertIn("colors face", ply.comments)
        got = np.round(rgb_of(ply["vertex"]) * 255)
        self.assertEqual({tuple(x) for x in got}, {tuple(x) for x in TET_C.astype(float)})

        write_off(mesh.replace(".ply", ".off"))
        r = run([mesh.replace(".ply", ".off"), "-o", out, "--count", "100", "--color", "0.2,0.4,1"])
        self.assertEqual(r.returncode, 0, r.stderr)
        ply = PlyData.read(out)
        self.assertIn("colors constant 0.2 0.4 1", ply.comments)
        np.testing.assert_allclose(rgb_of(ply["vertex"]), np.tile([0.2, 0.4, 1.0], (100, 1)), atol=1e-6)

    def test_default_count_scale_no_center_and_stdout(self):
        mesh = self.path("t.obj")
        write_obj(mesh)
        r = run([mesh, "-o", "-", "--no-center", "--sh-degree", "1"])
        self.assertEqual(r.returncode, 0, r.stderr)
        v = PlyData.read(io.BytesIO(r.stdout))["vertex"]
        self.assertEqual(v.count, round(50000 * tet_area()))  # 50,000 per m² (0.09 m²: 4,500)
        self.assertEqual(sum(p.name.startswith("f_rest_") for p in v.properties), 9)
        xyz = np.stack([v["x"], v["y"], v["z"]], 1)
        self.assertTrue(np.all(xyz >= TET_V.min(0) - 1e-6) and np.all(xyz <= TET_V.max(0) + 1e-6))
        # --scale 10: 100x the area → 50,000 · 9 m², capped at 20,000; positions 10x about the centre.
        out = self.path("big.ply")
        self.assertEqual(run([mesh, "-o", out, "--scale", "10"]).returncode, 0)
        ply = PlyData.read(out)
        self.assertEqual(ply["vertex"].count, min(20000, round(50000 * 100 * tet_area())))
        self.assertIn("scale 10", ply.comments)
        big = np.stack([ply["vertex"][k] for k in "xyz"], 1)
        np.testing.assert_allclose(big.max(0) - big.min(0), 10 * (TET_V.max(0) - TET_V.min(0)), rtol=0.05)

    def test_seed_reproducible(self):
        mesh = self.path("t.stl")
        write_stl(mesh)
        a, b, c = (self.path(n) for n in ("a.ply", "b.ply", "c.ply"))
        for path, seed in ((a, "3"), (b, "3"), (c, "4")):
            self.assertEqual(run([mesh, "--count", "500", "--seed", seed, "-o", path]).returncode, 0)
        def read(p):
            with open(p, "rb") as f:
                return f.read()

        self.assertEqual(read(a), read(b))
        self.assertNotEqual(read(a), read(c))

    def test_the_shipped_objects(self):
        objects = os.path.join(os.environ.get("GH_DATA_DIR", ""), "objects")
        if not os.path.isdir(objects):
            self.skipTest("no data/objects")
        for name, length in (("sword", 0.92), ("axe", 0.69), ("ball", 0.22)):
            out = self.path(name + ".ply")
            r = run([os.path.join(objects, name + ".ply"), "-o", out, "-q"])
            self.assertEqual(r.returncode, 0, r.stderr)
            ply = PlyData.read(out)
            self.assertIn("colors vertex", ply.comments)
            xyz = np.stack([ply["vertex"][k] for k in "xyz"], 1)
            self.assertAlmostEqual(float(np.ptp(xyz[:, 1])), length, delta=0.02)  # long axis along +Y


class Bad(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.d = self.tmp.name
        self.out = os.path.join(self.d, "out.ply")

    def tearDown(self):
        self.tmp.cleanup()

    def fails(self, args, code, *needles):
        before = set(os.listdir(self.d))
        r = run(args + ["-o", self.out])
        self.assertEqual(r.returncode, code, r.stderr)
        err = r.stderr.decode()
        self.assertEqual(err.count("\n"), 1, err)
        self.assertTrue(err.startswith("mesh2gs: "), err)
        for n in needles:
            self.assertIn(n, err)
        self.assertFalse(os.path.exists(self.out))
        self.assertEqual(set(os.listdir(self.d)), before)  # no temporary left behind
        return err

    def mesh(self, name, data):
        path = os.path.join(self.d, name)
        with open(path, "wb") as f:
            f.write(data)
        return path

    def test_usage_errors_exit_2(self):
        good = os.path.join(self.d, "t.obj")
        write_obj(good)
        self.fails([good, "--opacity", "1.5"], 2, "--opacity")
        self.fails([good, "--flatness", "0"], 2, "--flatness")
        self.fails([good, "--sh-degree", "4"], 2, "--sh-degree")
        self.fails([good, "--count", "-3"], 2, "--count")
        self.fails([good, "--color", "0.5,0.5"], 2, "--color")
        self.fails([good, "--color", "2,0,0"], 2, "--color")
        self.fails([good, "--scale", "0"], 2, "--scale")
        self.fails([good, "--no-such-flag"], 2)
        self.fails([], 2, "mesh")

    def test_truncated_ply(self):
        good = os.path.join(self.d, "t.ply")
        write_ply(good)
        data = open(good, "rb").read()
        os.remove(good)
        self.fails([self.mesh("cut.ply", data[: len(data) - 30])], 1, "cut.ply")

    def test_garbage_and_empty_meshes(self):
        self.fails([self.mesh("junk.obj", b"hello, this is not a mesh\n\x00\xff")], 1, "junk.obj")
        self.fails([self.mesh("junk.ply", b"ply\nformat nonsense\n")], 1, "junk.ply")
        self.fails([self.mesh("junk.stl", b"\x01\x02")], 1, "junk.stl")
        self.fails([self.mesh("points.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\n")], 1, "points.obj", "no triangle")
        self.fails([self.mesh("flat.obj", b"v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n")], 1, "flat.obj", "zero area")

    def test_nan_vertex(self):
        path = os.path.join(self.d, "nan.ply")
        verts = TET_V.copy()
        verts[2, 1] = np.nan
        write_ply(path, verts=verts)
        self.fails([path], 1, "nan.ply", "vertex 2", "non-finite")

    def test_missing_and_unknown_files(self):
        self.fails([os.path.join(self.d, "absent.obj")], 1, "absent.obj")
        self.fails([self.mesh("mesh.xyz", b"0 0 0\n")], 1, "mesh.xyz", "unknown mesh format")

    def test_unwritable_output(self):
        good = os.path.join(self.d, "t.obj")
        write_obj(good)
        self.out = os.path.join(self.d, "missing_dir", "out.ply")
        self.fails([good], 1, "missing_dir")


if __name__ == "__main__":
    cli_main.main(["BIN"])
