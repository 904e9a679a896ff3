#!/usr/bin/env python3
"""numpy reads what our writer writes: every readable fixture goes through npz_roundtrip_tool (stored and
deflated) and numpy.load must give the same keys in order, dtypes (as little-endian), shapes and bits.
The rejected fixtures must make the tool fail with exit code 1 and a message naming the key. Finally an
archive of 70000 members checks our ZIP64 end records.

usage: check_npz_numpy.py NPZ_ROUNDTRIP_TOOL FIXTURE_DIR
"""
import json
import os
import subprocess
import sys
import tempfile
import zipfile

import numpy as np


def same(a, b):
    if a.dtype.newbyteorder("<") != b.dtype or a.shape != b.shape:
        return False
    # Compare bits, so NaN payloads and -0.0 count; our writer always writes little-endian C order.
    return np.ascontiguousarray(a.astype(b.dtype)).tobytes() == np.ascontiguousarray(b).tobytes()


def main():
    tool, fixtures = sys.argv[1], sys.argv[2]
    with open(os.path.join(fixtures, "expected.json"), encoding="utf-8") as f:
        expected = json.load(f)
    failures = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in expected["arrays"]:
            src = os.path.join(fixtures, name)
            for mode, method in (("store", zipfile.ZIP_STORED), ("deflate", zipfile.ZIP_DEFLATED)):
                out = os.path.join(tmp, f"{mode}_{name}")
                subprocess.run([tool, src, out, mode], check=True)
                with zipfile.ZipFile(out) as zf:
                    if zf.testzip() is not None:
                        failures.append(f"{name} ({mode}): bad CRC")
                    if any(i.compress_type != method for i in zf.infolist()):
                        failures.append(f"{name} ({mode}): wrong compression method")
                with np.load(src) as want, np.load(out) as got:
                    if list(want.keys()) != list(got.keys()):
                        failures.append(f"{name} ({mode}): keys {list(got.keys())} != {list(want.keys())}")
                        continue
                    for key in want.keys():
                        if not same(want[key], got[key]):
                            failures.append(f"{name} ({mode}): key '{key}' differs")
        for name, info in expected["rejected"].items():
            r = subprocess.run([tool, os.path.join(fixtures, name), os.path.join(tmp, "x.npz"), "store"],
                               capture_output=True, text=True)
            if r.returncode != 1 or f"key '{info['key']}'" not in r.stderr or info["message"] not in r.stderr:
                failures.append(f"{name}: expected exit 1 naming key '{info['key']}', got {r.returncode}: {r.stderr}")
            if os.path.exists(os.path.join(tmp, "x.npz")):
                failures.append(f"{name}: a failed run left an output file")
        many = os.path.join(tmp, "many.npz")
        subprocess.run([tool, "--many", "70000", many], check=True)
        with np.load(many) as got:
            keys = list(got.keys())
            if len(keys) != 70000 or keys[69999] != "k69999":
                failures.append(f"many.npz: {len(keys)} keys")
            for i in (0, 1, 65534, 65535, 65536, 69999):
                v = got[f"k{i}"]
                if v.dtype != np.int32 or v.shape != () or int(v) != i:
                    failures.append(f"many.npz: k{i} = {v!r}")
    for f in failures:
        print("FAIL", f)
    print(f"check_npz_numpy: {len(expected['arrays'])} fixtures x 2 modes, {len(expected['rejected'])} rejected,"
          f" ZIP64 archive: {'FAILED' if failures else 'ok'}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
