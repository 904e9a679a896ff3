"""CLI tests of the real fuse binary on latents from the real motiongen (tiny models trained here in a few
seconds): pose.npz's layout read back by numpy, the --no-fusion ablation, the pipe, bad input → exit 1 with one
stderr line naming the file and key, usage → exit 2.

usage: fuse_cli_test.py FUSE_BINARY MOTIONGEN_BINARY [TestCase.test_name ...]
       fuse_cli_test.py --list
"""
import atexit
import os
import shutil
import subprocess
import tempfile
import unittest

import numpy as np

import cli_main

BIN = None
MOTIONGEN = None
PARTS = ["head", "left_arm", "right_arm", "torso", "left_leg", "right_leg"]
_DIR = {}


def run(args, timeout=300, binary=None):
    return subprocess.run([binary or BIN] + args, capture_output=True, timeout=timeout)


def fixture():
    """Tiny part + fusion models and one latents.npz (2 samples), made once per process."""
    if "d" not in _DIR:
        d = tempfile.mkdtemp(prefix="gh_fuse_cli_")
        atexit.register(shutil.rmtree, d, True)
        corpus, models = os.path.join(d, "c.npz"), os.path.join(d, "models")
        for args, b in [(["corpus", "--synthetic", "--count", "40", "--split", "train", "--no-parse", "-o", corpus],
                         MOTIONGEN),
                        (["train", "--corpus", corpus, "--out", models, "--tiny", "--ae-steps", "60", "--dm-steps",
                          "60", "--batch", "16", "-q", "--threads", "1"], MOTIONGEN),
                        (["train", "--corpus", corpus, "--out", models, "--steps", "60", "--batch", "16", "-q",
                          "--threads", "1"], BIN)]:
            r = run(args, binary=b)
            assert r.returncode == 0, r.stderr
        parts = os.path.join(d, "p.npz")
        np.savez(parts, text=np.array("a person raises the left arm"), part_names=np.array(PARTS),
                 part_texts=np.array(["do nothing", "raise the left arm"] + ["do nothing"] * 4))
        r = run([parts, "-o", os.path.join(d, "l.npz"), "--samples", "2", "--steps", "5", "--models", models],
                binary=MOTIONGEN)
        assert r.returncode == 0, r.stderr
        _DIR["d"] = d
    return _DIR["d"]


class Good(unittest.TestCase):
    def test_help_and_version(self):
        r = run(["--help"])
        self.assertEqual(r.returncode, 0)
        self.assertIn(b"--no-fusion", r.stdout)
        self.assertIn(b"--beta-noise", r.stdout)
        r = run(["--version"])
        self.assertTrue(r.stdout.startswith(b"fuse "))

    def test_pose_layout(self):
        d = fixture()
        out = os.path.join(d, "pose.npz")
        r = run([os.path.join(d, "l.npz"), "-o", out, "--models", os.path.join(d, "models")])
        self.assertEqual(r.returncode, 0, r.stderr)
        p = np.load(out)
        self.assertEqual(p["poses"].shape, (2, 72))
        self.assertEqual(p["poses"].dtype, np.float32)
        self.assertEqual(p["betas"].shape, (2, 10))
        self.assertEqual(p["trans"].shape, (2, 3))
        self.assertEqual(p["joints"].shape, (2, 24, 3))
        self.assertEqual(str(p["gender"]), "neutral")
        self.assertEqual(p["z"].shape, (2, 6, 16))  # carried forward
        self.assertEqual(str(p["text"]), "a person raises the left arm")
        self.assertTrue(np.isfinite(p["poses"]).all())
        self.assertTrue((np.linalg.norm(p["poses"].reshape(2, 24, 3), axis=-1) <= np.pi + 1e-4).all())
        self.assertFalse(p["betas"].any())
        r = run([os.path.join(d, "l.npz"), "-o", out, "--models", os.path.join(d, "models"), "--beta-noise", "0.1",
                 "--seed", "3"])
        self.assertEqual(r.returncode, 0, r.stderr)
        b = np.load(out)["betas"]
        self.assertTrue(0.01 < b.std() < 0.3)

    def test_no_fusion_and_pipe(self):
        d = fixture()
        with open(os.path.join(d, "l.npz"), "rb") as f:
            r = subprocess.run([BIN, "-", "-o", "-", "--no-fusion", "--models", os.path.join(d, "models")],
                               stdin=f, capture_output=True, timeout=300)
        self.assertEqual(r.returncode, 0, r.stderr)
        out = os.path.join(d, "nf.npz")
        with open(out, "wb") as f:
            f.write(r.stdout)
        p = np.load(out)
        self.assertEqual(p["poses"].shape, (2, 72))
        self.assertFalse(bool(p["fusion"]))


class Bad(unittest.TestCase):
    def assertOneLineError(self, r, *needles):
        self.assertEqual(r.returncode, 1, r.stderr)
        lines = r.stderr.decode().strip().splitlines()
        self.assertEqual(len(lines), 1, r.stderr)
        self.assertTrue(lines[0].startswith("fuse: "), lines[0])
        for n in needles:
            self.assertIn(n, lines[0])

    def test_fuse_never_loads_libtorch_and_train_needs_its_companion(self):
        dynamic = subprocess.run(["readelf", "-d", BIN], capture_output=True, text=True, check=True).stdout
        self.assertIn("NEEDED", dynamic)
        for lib in ("libtorch", "libc10"):
            self.assertNotIn(lib, dynamic)
        with tempfile.TemporaryDirectory() as d:
            lone = os.path.join(d, "fuse")
            shutil.copy(BIN, lone)
            r = subprocess.run([lone, "train", "--corpus", "c.npz", "--out", d], capture_output=True, timeout=60)
            self.assertOneLineError(r, os.path.join(d, "fuse-train"), "must be installed beside fuse")

    def test_wrong_part_count_and_missing_keys(self):
        d = fixture()
        models = os.path.join(d, "models")
        lat = dict(np.load(os.path.join(d, "l.npz")))
        bad, out = os.path.join(d, "bad.npz"), os.path.join(d, "bad_pose.npz")
        np.savez(bad, **dict(lat, z=lat["z"][:, :5]))
        self.assertOneLineError(run([bad, "-o", out, "--models", models]), "bad.npz", "'z'", "(2,5,16)")
        np.savez(bad, **dict(lat, z=np.zeros((2, 6, 8), np.float32)))
        self.assertOneLineError(run([bad, "-o", out, "--models", models]), "bad.npz", "'z'")
        np.savez(bad, **{k: v for k, v in lat.items() if k != "text_emb"})
        self.assertOneLineError(run([bad, "-o", out, "--models", models]), "bad.npz", "text_emb")
        z = lat["z"].copy()
        z[0, 0, 0] = np.nan
        np.savez(bad, **dict(lat, z=z))
        self.assertOneLineError(run([bad, "-o", out, "--models", models]), "bad.npz", "'z'")
        np.savez(bad, **dict(lat, prompt_index=np.array([0, 3], np.int32)))
        self.assertOneLineError(run([bad, "-o", out, "--models", models]), "prompt_index")
        self.assertFalse(os.path.exists(out))

    def test_missing_and_mismatched_fusion_weights(self):
        d = fixture()
        lat, out = os.path.join(d, "l.npz"), os.path.join(d, "o.npz")
        m = os.path.join(d, "m2")
        shutil.rmtree(m, ignore_errors=True)
        shutil.copytree(os.path.join(d, "models"), m)
        os.remove(os.path.join(m, "fusion.npz"))
        self.assertOneLineError(run([lat, "-o", out, "--models", m]), "fusion.npz", "make train")
        shutil.copy(os.path.join(m, "head.npz"), os.path.join(m, "fusion.npz"))
        self.assertOneLineError(run([lat, "-o", out, "--models", m]), "fusion.npz", "tensor '")
        self.assertFalse(os.path.exists(out))

    def test_usage_errors_exit_2(self):
        for args in [[], ["l.npz", "--beta-noise", "-1"], ["train"], ["train", "--corpus", "c.npz"], ["--bogus"]]:
            r = run(args)
            self.assertEqual(r.returncode, 2, (args, r.stderr))
            self.assertEqual(len(r.stderr.decode().strip().splitlines()), 1, r.stderr)


if __name__ == "__main__":
    cli_main.main(["BIN", "MOTIONGEN"])
