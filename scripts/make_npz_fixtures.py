#!/usr/bin/env python3
"""Writes the NPZ test fixtures in tests/data/npz/ with numpy, once; they are committed.

Run from the repository root: .venv/bin/python scripts/make_npz_fixtures.py
The C++ reader test (tests/io/npz_test.cpp) compares each array against expected.json field by field, and
tests/io/check_npz_numpy.py round-trips the readable ones through our writer back into numpy.
"""
import io
import json
import math
import os
import zipfile

import numpy as np

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "data", "npz")


def every_dtype():
    return {
        "b1": np.array([True, False, True]),
        "i1": np.array([-128, 0, 127], np.int8),
        "i2": np.array([-32768, 1, 32767], np.int16),
        "i4": np.array([-2**31, 2, 2**31 - 1], np.int32),
        "i8": np.array([-2**63, 3, 2**63 - 1], np.int64),
        "u1": np.array([0, 1, 255], np.uint8),
        "u2": np.array([0, 2, 65535], np.uint16),
        "u4": np.array([0, 3, 2**32 - 1], np.uint32),
        "u8": np.array([0, 4, 2**64 - 1], np.uint64),
        "f2": np.array([0.0, -1.5, 65504.0, 6e-8, np.inf, np.nan], np.float16),  # 6e-8: a subnormal
        "f4": np.array([[1.5, -2.25, 3.4028235e38], [1e-45, -0.0, -np.inf]], np.float32),
        "f8": np.array([math.pi, -1e300, 5e-324, np.nan]),
        "scalar_f8": np.array(2.5),
        "scalar_i8": np.array(-7, np.int64),
        "empty": np.zeros((0, 3), np.float32),
        "cube": np.arange(24, dtype=np.int16).reshape(2, 3, 4),
        "text": np.array(["hello", "héllo wörld", "日本語", "🙂 emoji", ""]),
        "word": np.array("naïve"),
        "ключ": np.array([1.25], np.float32),  # a non-ASCII member name (UTF-8 flag in the ZIP)
    }


def big_endian():
    return {
        "f8": np.array([1.0, -2.5, 1e300], ">f8"),
        "i4": np.array([[1, -2], [3, -4]], ">i4"),
        "u2": np.array([1, 258, 65535], ">u2"),
        "f2": np.array([1.0, -0.5, 6e-8], ">f2"),
        "i8": np.array(-5, ">i8"),
        "text": np.array(["abc", "ü€"], ">U3"),
    }


def fortran():
    return {
        "f4": np.asfortranarray(np.arange(6, dtype=np.float32).reshape(2, 3)),
        "i2": np.asfortranarray(np.arange(24, dtype=np.int16).reshape(2, 3, 4)),
        "text": np.asfortranarray(np.array([["a", "bb"], ["ccc", "dddd"]])),
        "f8_be": np.asfortranarray(np.arange(6, dtype=">f8").reshape(3, 2)),
    }


def zip_of_npy(path, arrays, version, compression=zipfile.ZIP_STORED):
    with zipfile.ZipFile(path, "w", compression) as zf:
        for key, arr in arrays.items():
            with zf.open(key + ".npy", "w") as f:
                np.lib.format.write_array(f, arr, version=version)


class Unseekable(io.RawIOBase):
    """A write-only stream: zipfile then streams each member with a data descriptor (flag bit 3)."""

    def __init__(self):
        self.data = bytearray()

    def writable(self):
        return True

    def write(self, b):
        self.data += b
        return len(b)


def data_descriptor(path, arrays):
    sink = Unseekable()
    with zipfile.ZipFile(sink, "w", zipfile.ZIP_DEFLATED) as zf:
        for key, arr in arrays.items():
            with zf.open(key + ".npy", "w") as f:
                np.lib.format.write_array(f, arr)
    with open(path, "wb") as f:
        f.write(bytes(sink.data))
    with zipfile.ZipFile(path) as zf:
        assert all(i.flag_bits & 0x08 for i in zf.infolist()), "expected data descriptors"


def json_value(x):
    if isinstance(x, str):
        return x
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    x = float(x)
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return x


def describe(arrays):
    out = {}
    for key, arr in arrays.items():
        out[key] = {
            "descr": arr.dtype.newbyteorder("<").str,
            "shape": list(arr.shape),
            "values": [json_value(v) for v in np.ascontiguousarray(arr).reshape(-1).tolist()],
        }
    return out


def main():
    os.makedirs(OUT, exist_ok=True)
    expected = {"arrays": {}, "rejected": {}}

    def put(name, arrays):
        expected["arrays"][name] = describe(arrays)

    np.savez(os.path.join(OUT, "dtypes_stored.npz"), **every_dtype())
    put("dtypes_stored.npz", every_dtype())
    np.savez_compressed(os.path.join(OUT, "dtypes_deflated.npz"), **every_dtype())
    put("dtypes_deflated.npz", every_dtype())
    np.savez(os.path.join(OUT, "big_endian.npz"), **big_endian())
    put("big_endian.npz", big_endian())
    np.savez_compressed(os.path.join(OUT, "fortran.npz"), **fortran())
    put("fortran.npz", fortran())

    versioned = {"m": np.arange(6, dtype=np.float32).reshape(2, 3), "s": np.array(["v", "ünï"])}
    zip_of_npy(os.path.join(OUT, "header_v2.npz"), versioned, (2, 0))
    put("header_v2.npz", versioned)
    zip_of_npy(os.path.join(OUT, "header_v3.npz"), versioned, (3, 0), zipfile.ZIP_DEFLATED)
    put("header_v3.npz", versioned)
    streamed = {"a": np.arange(5, dtype=np.int32), "b": np.array([[0.5, 1.5]])}
    data_descriptor(os.path.join(OUT, "data_descriptor.npz"), streamed)
    put("data_descriptor.npz", streamed)
    np.savez(os.path.join(OUT, "empty_archive.npz"))
    put("empty_archive.npz", {})

    rejected = {
        "object.npz": ("obj", np.array([{"a": 1}, None], dtype=object), "object array"),
        "structured.npz": ("rec", np.zeros(2, dtype=[("x", "<f4"), ("y", "<i4")]), "structured dtype"),
        "datetime.npz": ("when", np.array(["2020-01-01"], dtype="datetime64[D]"), "datetime dtype"),
        "complex.npz": ("z", np.array([1 + 2j], np.complex64), "unsupported dtype '<c8'"),
    }
    for name, (key, arr, message) in rejected.items():
        np.savez(os.path.join(OUT, name), ok=np.arange(2), **{key: arr})
        expected["rejected"][name] = {"key": key, "message": message}

    # One line per array keeps the file small and its diffs readable.
    def dumps(x):
        return json.dumps(x, ensure_ascii=False)

    lines = []
    for section, files in expected.items():
        entries = []
        for name, arrays in files.items():
            if section == "rejected":
                entries.append(f"  {dumps(name)}: {dumps(arrays)}")
                continue
            body = ",\n".join(f"   {dumps(k)}: {dumps(v)}" for k, v in arrays.items())
            entries.append(f"  {dumps(name)}: {{\n{body}\n  }}" if body else f"  {dumps(name)}: {{}}")
        lines.append(f" {dumps(section)}: {{\n" + ",\n".join(entries) + "\n }")
    text = "{\n" + ",\n".join(lines) + "\n}\n"
    assert json.loads(text) == expected
    with open(os.path.join(OUT, "expected.json"), "w", encoding="utf-8") as f:
        f.write(text)
    total = sum(os.path.getsize(os.path.join(OUT, n)) for n in os.listdir(OUT))
    print(f"make_npz_fixtures: wrote {len(os.listdir(OUT))} files, {total} bytes, to {os.path.normpath(OUT)}")


if __name__ == "__main__":
    main()
