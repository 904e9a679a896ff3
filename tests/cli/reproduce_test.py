"""`make reproduce` end to end: scripts/reproduce.sh in quick mode (REPRODUCE_QUICK=1) into a temporary folder, then
the report read back — every table's numbers finite, every PNG it shows a real PNG, the machine section there —
and a bad variable → exit 1 with one line naming it.

usage: reproduce_test.py BUILD_DIR [TestCase.test_name ...]
       reproduce_test.py --list
"""
import math
import os
import re
import struct
import subprocess
import tempfile
import unittest
import zlib

import cli_main
from oip_server import Server

BUILD = None
SCRIPT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scripts", "reproduce.sh")
NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def reproduce(out, **env):
    e = dict(os.environ, REPRODUCE_QUICK="1")
    for k in ("REPRODUCE_CORPUS", "REPRODUCE_MODELS", "GUIDANCE_URL", "CLIP_URL"):
        e.pop(k, None)
    e.update(env)
    return subprocess.run(["bash", SCRIPT, BUILD, out], capture_output=True, text=True, env=e, timeout=900)


def check_png(path):
    """Signature, IHDR first with a non-zero size, every chunk's CRC, an IEND: a PNG, not just a file."""
    with open(path, "rb") as f:
        data = f.read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "%s: no PNG signature" % path
    pos, kinds = 8, []
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + length]
        crc = struct.unpack(">I", data[pos + 8 + length:pos + 12 + length])[0]
        assert zlib.crc32(kind + body) & 0xFFFFFFFF == crc, "%s: bad CRC in %s" % (path, kind)
        if not kinds:
            assert kind == b"IHDR", "%s: first chunk %s, not IHDR" % (path, kind)
            w, h = struct.unpack(">II", body[:8])
            assert w > 0 and h > 0, "%s: IHDR size %dx%d" % (path, w, h)
        kinds.append(kind)
        pos += 12 + length
    assert kinds[-1] == b"IEND" and b"IDAT" in kinds, "%s: chunks %s" % (path, kinds)


def tables(md):
    """Markdown tables as (title, header, rows): the nearest '## ' heading above each."""
    out, title, lines = [], "", md.splitlines()
    i = 0
    while i < len(lines):
        if lines[i].startswith("## "):
            title = lines[i][3:]
        if lines[i].startswith("|") and i + 1 < len(lines) and lines[i + 1].startswith("|---"):
            header = [c.strip() for c in lines[i].strip("|").split("|")]
            rows = []
            i += 2
            while i < len(lines) and lines[i].startswith("|"):
                rows.append([c.strip() for c in lines[i].strip().strip("|").split("|")])
                i += 1
            out.append((title, header, rows))
            continue
        i += 1
    return out


class Reproduce(unittest.TestCase):
    def check_report(self, out):
        """report.md: the sections, the machine, finite numbers in every table, real PNGs, every citation listed."""
        md = open(os.path.join(out, "report.md")).read()
        for section in ("## Machine", "Table 2", "Table 3", "Table 5", "Table 6", "AvatarGO", "Splat benchmark",
                        "## Commands"):
            self.assertIn(section, md)
        for key in ("CPU", "cores", "memory", "load average", "compiler", "git commit", "date"):
            self.assertRegex(md, r"\| %s[^|]*\| \S" % key)
        found = tables(md)
        self.assertGreaterEqual(len(found), 7)
        for title, header, rows in found:
            if title == "Machine":
                continue
            self.assertTrue(rows, title)
            numbers = 0
            for row in rows:
                self.assertEqual(len(row), len(header), (title, row))
                for cell in row[1:]:
                    low = cell.lower()
                    for bad in ("nan", "inf", "n/a", "none"):
                        self.assertNotRegex(low, r"\b%s\b" % re.escape(bad), (title, row))
                    if cell.startswith("[#"):  # the command citation
                        continue
                    for v in NUMBER.findall(cell):
                        self.assertTrue(math.isfinite(float(v)), (title, cell))
                        numbers += 1
            self.assertGreater(numbers, 0, title)
        pngs = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
        self.assertGreaterEqual(len(pngs), 5)
        for p in pngs:
            path = os.path.join(out, p)
            self.assertTrue(os.path.isfile(path), p)
            check_png(path)
        listed = set(int(x) for x in re.findall(r"^(\d+)\. \[", md, re.M))
        for cid in re.findall(r"#(\d+)", md):
            self.assertIn(int(cid), listed)
        return md

    def test_quick_report(self):
        with tempfile.TemporaryDirectory() as d:
            out = os.path.join(d, "report")
            r = reproduce(out)
            self.assertEqual(r.returncode, 0, r.stderr[-2000:])
            self.assertIn("stage 1/", r.stdout)  # a progress line per stage
            self.check_report(out)

    def test_guidance_and_clip_urls(self):
        """GUIDANCE_URL and CLIP_URL honoured: the toy OIP server (tests/net/oip_gmm_server.py) serves both."""
        with tempfile.TemporaryDirectory() as d, Server() as s:
            out = os.path.join(d, "report")
            r = reproduce(out, GUIDANCE_URL=s.url, CLIP_URL=s.url)
            self.assertEqual(r.returncode, 0, r.stderr[-2000:])
            md = self.check_report(out)
            self.assertIn("| remote (`%s`" % s.url, md)
            self.assertIn("## CLIP-S", md)
            self.assertIn("--guide remote --server %s" % s.url, md)
            self.assertIn("--clip-server %s" % s.url, md)

    def test_missing_corpus_is_one_line(self):
        with tempfile.TemporaryDirectory() as d:
            out = os.path.join(d, "report")
            r = reproduce(out, REPRODUCE_CORPUS=os.path.join(d, "nope.npz"))
            self.assertEqual(r.returncode, 1)
            self.assertEqual(len(r.stderr.strip().splitlines()), 1, r.stderr)
            self.assertIn("REPRODUCE_CORPUS=", r.stderr)
            self.assertIn("nope.npz", r.stderr)
            self.assertFalse(os.path.exists(os.path.join(out, "report.md")))

    def test_bad_url_and_usage(self):
        with tempfile.TemporaryDirectory() as d:
            r = reproduce(os.path.join(d, "report"), GUIDANCE_URL="gpu-box:8000")
            self.assertEqual(r.returncode, 1)
            self.assertEqual(len(r.stderr.strip().splitlines()), 1, r.stderr)
            self.assertIn("GUIDANCE_URL=gpu-box:8000", r.stderr)
            r = subprocess.run(["bash", SCRIPT, BUILD], capture_output=True, text=True)
            self.assertEqual(r.returncode, 2)


if __name__ == "__main__":
    cli_main.main(["BUILD"])
