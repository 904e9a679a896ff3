"""Shared pieces of scripts/reproduce: the command runner that records every command it runs (the report names the
exact command behind each number), the machine description, Markdown tables and the small files the stages need
(a cube of Gaussians as a PLY)."""
import json
import os
import platform
import re
import shlex
import subprocess
import sys
import time

import numpy as np


class Failure(Exception):
    """One line for the user: the stage, the command and its last stderr line."""


class Runner:
    def __init__(self, build, out, work):
        self.build, self.out, self.work = os.path.abspath(build), os.path.abspath(out), os.path.abspath(work)
        self.commands = []  # (id, stage, shell text, seconds)
        self.stage = ""

    def tool(self, name):
        """build/tools/NAME/NAME, or build/bench/NAME for the benchmark binaries."""
        for p in (os.path.join(self.build, "tools", name, name), os.path.join(self.build, "bench", name),
                  os.path.join(self.build, "tools", "motiongen", name)):
            if os.access(p, os.X_OK):
                return p
        raise Failure("%s is not built in %s (make build)" % (name, self.build))

    def w(self, *names):
        """A path in the work folder."""
        return os.path.join(self.work, *names)

    def show(self, cmd):
        """The command as the report prints it: $BUILD and $WORK instead of this run's absolute paths."""
        text = shlex.join(str(c) for c in cmd)
        return text.replace(self.work, "$WORK").replace(self.build, "$BUILD").replace(self.out, "$OUT")

    def run(self, cmd, stdin=None, check=True, env=None, stream=None):
        """Runs cmd, records it, returns (CompletedProcess-like, command id). With `stream`, stderr lines are
        passed to stream(line, seconds since start) as they arrive (sdsrefine's per-iteration log)."""
        cmd = [str(c) for c in cmd]
        cid = len(self.commands) + 1
        t0 = time.time()
        full_env = dict(os.environ, **(env or {}))
        if stream is None:
            r = subprocess.run(cmd, capture_output=True, stdin=stdin, env=full_env)
            stderr = r.stderr.decode(errors="replace")
            rc, stdout = r.returncode, r.stdout.decode(errors="replace")
        else:
            p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=full_env)
            lines = []
            for raw in p.stderr:
                line = raw.decode(errors="replace").rstrip("\n")
                lines.append(line)
                stream(line, time.time() - t0)
            stdout = p.stdout.read().decode(errors="replace")
            rc = p.wait()
            stderr = "\n".join(lines)
        dt = time.time() - t0
        self.commands.append((cid, self.stage, self.show(cmd), dt))
        if check and rc != 0:
            last = [l for l in stderr.splitlines() if l.strip()]
            raise Failure("%s: `%s` failed (exit %d): %s" % (self.stage, os.path.basename(cmd[0]), rc,
                                                            last[-1] if last else "no message"))
        return Result(rc, stdout, stderr, dt), cid

    def cite(self, ids):
        """'[#3, #4]': command ids as the report's Commands list numbers them."""
        ids = ids if isinstance(ids, (list, tuple)) else [ids]
        return "[" + ", ".join("#%d" % i for i in ids) + "]"


class Result:
    def __init__(self, rc, stdout, stderr, seconds):
        self.returncode, self.stdout, self.stderr, self.seconds = rc, stdout, stderr, seconds


def progress(msg):
    print("reproduce: " + msg, flush=True)


def fmt(v, digits=4):
    """A table cell: finite numbers with `digits` significant digits, else 'n/a'."""
    if v is None:
        return "n/a"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    v = float(v)
    if not np.isfinite(v):
        return "n/a"
    if v != 0 and (abs(v) < 1e-3 or abs(v) >= 1e6):
        return "%.*e" % (max(digits - 1, 1), v)
    return "%.*g" % (digits, v)


def table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for r in rows:
        lines.append("| " + " | ".join(str(c) for c in r) + " |")
    return "\n".join(lines)


def write_csv(path, header, rows):
    with open(path, "w") as f:
        f.write(",".join(header) + "\n")
        for r in rows:
            f.write(",".join("" if c is None else str(c) for c in r) + "\n")


def machine(build, repo):
    """CPU model, cores, RAM, load, compiler, commit, date: the conditions the figures were taken under."""
    cpu, flags, mem = platform.processor(), set(), None
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
            elif line.startswith("flags") and not flags:
                flags = set(line.split(":", 1)[1].split())
        for line in open("/proc/meminfo"):
            if line.startswith("MemTotal:"):
                mem = int(line.split()[1]) / 2**20
    except OSError:
        pass
    compiler, build_type = "unknown", "unknown"
    try:
        cache = open(os.path.join(build, "CMakeCache.txt")).read()
        m = re.search(r"^CMAKE_CXX_COMPILER:\w+=(.*)$", cache, re.M)
        if m:
            v = subprocess.run([m.group(1), "--version"], capture_output=True, text=True).stdout.splitlines()
            compiler = "%s (%s)" % (m.group(1), v[0] if v else "?")
        m = re.search(r"^CMAKE_BUILD_TYPE:\w+=(.*)$", cache, re.M)
        build_type = m.group(1) if m else build_type
    except OSError:
        pass

    def git(*a):
        r = subprocess.run(["git", "-C", repo] + list(a), capture_output=True, text=True)
        return r.stdout.strip() if r.returncode == 0 else ""

    commit = git("rev-parse", "HEAD") or "unknown"
    dirty = git("status", "--porcelain", "--untracked-files=no")
    return {"cpu": cpu, "cores": os.cpu_count(), "memory_gb": round(mem, 1) if mem else None,
            "isa": [f for f in ("sse2", "avx2", "fma", "avx512f") if f in flags],
            "load_average": [round(x, 2) for x in os.getloadavg()], "compiler": compiler,
            "build_type": build_type, "commit": commit, "tree": "modified" if dirty else "clean",
            "subject": git("log", "-1", "--format=%s")[:100],
            "date_utc": time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime()), "platform": platform.platform(),
            "python": sys.version.split()[0]}


def write_gaussian_ply(path, means, rgb, scale, opacity_logit=3.0):
    """An INRIA-layout binary PLY (SH degree 0, no binding: any object)."""
    n = len(means)
    names = ["x", "y", "z", "nx", "ny", "nz", "f_dc_0", "f_dc_1", "f_dc_2", "opacity", "scale_0", "scale_1",
             "scale_2", "rot_0", "rot_1", "rot_2", "rot_3"]
    v = np.zeros((n, len(names)), "<f4")
    v[:, 0:3] = means
    v[:, 6:9] = (np.asarray(rgb) - 0.5) / 0.28209479177387814
    v[:, 9] = opacity_logit
    v[:, 10:13] = np.log(scale)
    v[:, 13] = 1
    head = "ply\nformat binary_little_endian 1.0\nelement vertex %d\n" % n
    head += "".join("property float %s\n" % k for k in names) + "end_header\n"
    with open(path, "wb") as f:
        f.write(head.encode())
        f.write(v.tobytes())


def box_ply(path, n=12, rgb=(0.85, 0.55, 0.2)):
    """Gaussians on the faces of a unit cube, n × n per face (6n² Gaussians): the held object."""
    g = (np.arange(n) + 0.5) / n - 0.5
    pts = []
    for axis in range(3):
        for side in (-0.5, 0.5):
            for a in g:
                for b in g:
                    p = [0.0, 0.0, 0.0]
                    p[axis], p[(axis + 1) % 3], p[(axis + 2) % 3] = side, a, b
                    pts.append(p)
    pts = np.array(pts)
    write_gaussian_ply(path, pts, np.tile(rgb, (len(pts), 1)), 0.5 / n)
    return len(pts)


def load_json(path):
    with open(path) as f:
        return json.load(f)
