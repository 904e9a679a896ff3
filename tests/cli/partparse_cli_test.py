"""CLI tests of the real partparse binary: outputs read back by numpy / json, every input path, and the LLM
backend against a scripted local HTTP server (garbage, errors, timeouts, fallback) → exit code, one stderr line.

usage: partparse_cli_test.py PARTPARSE_BINARY [TestCase.test_name ...]
       partparse_cli_test.py --list   (the cases, one a line: CMake registers each as cli_partparse_<case>)
"""
import http.server
import json
import os
import socket
import subprocess
import tempfile
import threading
import time
import unittest

import numpy as np

import cli_main

BIN = None
PARTS = ["head", "left_arm", "right_arm", "torso", "left_leg", "right_leg"]


def run(args, stdin=None, env=None, timeout=60):
    e = dict(os.environ)
    if env:
        e.update(env)
    return subprocess.run([BIN] + args, input=stdin, capture_output=True, env=e, timeout=timeout)


def write(path, data):
    with open(path, "wb" if isinstance(data, bytes) else "w") as f:
        f.write(data)


def read_json(path):
    with open(path) as f:
        return json.load(f)


def answer(**over):
    a = {"text": "a person kicks with the left leg", "appearance": "Iron Man", "head": "do nothing",
         "left_arm": "do nothing", "right_arm": "do nothing", "torso": "do nothing",
         "left_leg": "kick with the left leg", "right_leg": "do nothing", "object": "", "contact_part": ""}
    a.update(over)
    return a


def completion(content):
    return json.dumps({"choices": [{"index": 0, "message": {"role": "assistant", "content": content}}]})


class FakeLlm:
    """A loopback HTTP server replying from a script: (status, body) pairs, or "silent": read the request and
    never answer (the handler holds the connection open until close(), however long the client waits)."""

    def __init__(self, script):
        self.script = list(script)
        self.requests = []
        self.closing = threading.Event()
        outer = self

        class Handler(http.server.BaseHTTPRequestHandler):
            def do_POST(self):
                n = int(self.headers.get("Content-Length", 0))
                outer.requests.append((self.path, dict(self.headers), json.loads(self.rfile.read(n))))
                step = outer.script.pop(0) if outer.script else (503, "out of script")
                if step == "silent":
                    outer.closing.wait()
                    return
                status, body = step
                data = body.encode()
                self.send_response(status)
                self.send_header("Content-Type", "application/json")
                self.send_header("Content-Length", str(len(data)))
                self.end_headers()
                self.wfile.write(data)

            def log_message(self, *args):
                pass

        self.server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.server.daemon_threads = True
        self.url = "http://127.0.0.1:%d" % self.server.server_address[1]
        threading.Thread(target=self.server.serve_forever, daemon=True).start()

    def close(self):
        self.closing.set()  # releases silent handlers first, so nothing outlives the test
        self.server.shutdown()
        self.server.server_close()


class Base(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.d = self.tmp.name

    def tearDown(self):
        self.tmp.cleanup()

    def assert_one_line_error(self, r, code, *needles):
        self.assertEqual(r.returncode, code, r.stderr)
        err = r.stderr.decode()
        lines = [l for l in err.splitlines() if l.strip()]
        self.assertEqual(len(lines), 1, err)
        self.assertTrue(lines[0].startswith("partparse: "), err)
        for n in needles:
            self.assertIn(n, lines[0])


class Good(Base):
    def test_help_and_version(self):
        r = run(["--help"])
        self.assertEqual(r.returncode, 0)
        for opt in [b"--text-file", b"--llm", b"--model", b"--api-key-env", b"--llm-fallback", b"--timeout"]:
            self.assertIn(opt, r.stdout)
        r = run(["--version"])
        self.assertEqual(r.returncode, 0)
        self.assertTrue(r.stdout.startswith(b"partparse "))

    def test_npz_single_read_by_numpy(self):
        out = os.path.join(self.d, "parts.npz")
        r = run(["Iron", "Man", "kicks", "with", "his", "left", "leg", "-o", out, "-q"])
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(r.stderr, b"")
        z = np.load(out)
        self.assertEqual(z["text"].shape, ())
        self.assertEqual(z["text"].dtype.kind, "U")
        self.assertEqual(str(z["text"]), "a person kicks with the left leg")
        self.assertEqual(str(z["appearance"]), "Iron Man")
        self.assertEqual(list(z["part_names"]), PARTS)
        self.assertEqual(z["part_texts"].shape, (6,))
        self.assertEqual(list(z["part_texts"]),
                         ["do nothing"] * 4 + ["kick forward with the left leg", "do nothing"])
        self.assertNotIn("object", z.files)
        self.assertEqual(str(z["parser"]), "meaning")

    def test_rules_backend(self):
        out = os.path.join(self.d, "parts.json")
        r = run(["Iron Man kicks with his left leg", "--parser", "rules", "-o", out])
        self.assertEqual(r.returncode, 0, r.stderr)
        j = read_json(out)
        self.assertEqual(j["part_texts"], ["do nothing"] * 4 + ["kick with the left leg", "do nothing"])
        self.assertEqual(j["parser"], "rules")
        r = run(["raise both arms", "--parser", "neural", "-o", out])
        self.assertEqual(r.returncode, 2)

    def test_meaning_backend_explicit_rest(self):
        out = os.path.join(self.d, "parts.json")
        r = run(["a woman bends her right knee with her arms at her sides", "-o", out])
        self.assertEqual(r.returncode, 0, r.stderr)
        j = read_json(out)
        self.assertEqual(j["part_texts"], ["do nothing"] * 5 + ["bend the right knee"])

    def test_motion_head_decides_the_moving_parts(self):
        """The part-motion head moves what the match alone misses ("boots": no inventory verb), and
        --motion-head none is the rules and the match alone."""
        out = os.path.join(self.d, "parts.json")
        prompt = "a man boots the ball with his left foot"
        r = run([prompt, "-o", out])
        self.assertEqual(r.returncode, 0, r.stderr)
        moving = [p for p, t in zip(PARTS, read_json(out)["part_texts"]) if t != "do nothing"]
        self.assertEqual(moving, ["left_leg"])
        r = run([prompt, "--motion-head", "none", "-o", out])
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(read_json(out)["part_texts"], ["do nothing"] * 6)

    def test_object_keys(self):
        out = os.path.join(self.d, "parts.npz")
        r = run(["a knight holding an axe in the right hand walks forward", "-o", out])
        self.assertEqual(r.returncode, 0, r.stderr)
        z = np.load(out)
        self.assertEqual(str(z["object"]), "axe")
        self.assertEqual(str(z["contact_part"]), "right hand")
        self.assertEqual(z["object"].shape, ())
        self.assertEqual(str(z["part_texts"][2]), "hold an axe in the right hand")

    def test_json_output(self):
        out = os.path.join(self.d, "parts.json")
        r = run(["raise both arms", "-o", out])
        self.assertEqual(r.returncode, 0, r.stderr)
        j = read_json(out)
        self.assertEqual(j["part_names"], PARTS)
        self.assertEqual(j["part_texts"][1:3], ["raise the left arm", "raise the right arm"])
        self.assertEqual(j["text"], "a person raises both arms")

    def test_stdin_batch_and_stdout_npz(self):
        prompts = b"raise both arms\n\n# a comment\nkick with left leg\na person holds a cup\n"
        r = run(["-", "-o", "-"], stdin=prompts)
        self.assertEqual(r.returncode, 0, r.stderr)
        out = os.path.join(self.d, "s.npz")
        write(out, r.stdout)
        z = np.load(out)
        self.assertEqual(z["text"].shape, (3,))
        self.assertEqual(z["part_texts"].shape, (3, 6))
        self.assertEqual(z["part_names"].shape, (6,))
        self.assertEqual(str(z["part_texts"][1, 4]), "kick forward with the left leg")
        self.assertEqual(list(z["object"]), ["", "", "cup"])
        self.assertEqual(list(z["contact_part"]), ["", "", "right hand"])

    def test_stdout_json_flag_and_single_stdin(self):
        r = run(["-", "-o", "-", "--json"], stdin=b"a person nods\n")
        self.assertEqual(r.returncode, 0, r.stderr)
        j = json.loads(r.stdout)
        self.assertEqual(j["part_texts"][0], "nod")

    def test_text_file_batch_json_and_forced_batch(self):
        f = os.path.join(self.d, "p.txt")
        write(f, "a person waves\na person jumps\n")
        out = os.path.join(self.d, "p.json")
        r = run(["--text-file", f, "-o", out])
        self.assertEqual(r.returncode, 0, r.stderr)
        j = read_json(out)
        self.assertEqual(len(j["records"]), 2)
        self.assertEqual(j["records"][0]["part_texts"][2], "wave the right hand")
        out = os.path.join(self.d, "b.npz")
        r = run(["a person waves", "--batch", "-o", out])
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(np.load(out)["part_texts"].shape, (1, 6))

    def test_embed(self):
        out = os.path.join(self.d, "e.npz")
        r = run(["raise both arms", "--embed", "-o", out])
        # Never skipped: `make deps` (scripts/fetch-minilm.sh) installs the weights, and a suite that passes
        # without them has not tested --embed.
        self.assertNotIn(b"MiniLM weights not found", r.stderr,
                         "the MiniLM weights are missing: run `make deps` (or set GH_MINILM_DIR)")
        self.assertEqual(r.returncode, 0, r.stderr)
        z = np.load(out)
        self.assertEqual(z["part_emb"].shape, (6, 384))
        self.assertEqual(z["part_emb"].dtype, np.float32)
        self.assertEqual(z["text_emb"].shape, (384,))
        np.testing.assert_allclose(np.linalg.norm(z["part_emb"], axis=1), 1.0, atol=1e-5)
        # Equal texts embed equally ("do nothing" ×4); the two arms' texts are close but not equal.
        np.testing.assert_allclose(z["part_emb"][0], z["part_emb"][3], atol=1e-6)
        cos = float(z["part_emb"][1] @ z["part_emb"][2])
        self.assertTrue(0.8 < cos < 0.9999, cos)
        # Batched: (N,6,384) / (N,384), and the same vectors as the single run.
        r = run(["-", "--embed", "-o", out], stdin=b"a person nods\nraise both arms\n")
        self.assertEqual(r.returncode, 0, r.stderr)
        b = np.load(out)
        self.assertEqual(b["part_emb"].shape, (2, 6, 384))
        self.assertEqual(b["text_emb"].shape, (2, 384))
        np.testing.assert_allclose(b["text_emb"][1], z["text_emb"], atol=1e-5)

    def test_llm_valid_answer(self):
        srv = FakeLlm([(200, completion(json.dumps(answer())))])
        try:
            out = os.path.join(self.d, "l.npz")
            r = run(["Iron Man kicks", "--llm", srv.url, "--model", "m", "--api-key-env", "GH_K", "-o", out],
                    env={"GH_K": "tok"})
            self.assertEqual(r.returncode, 0, r.stderr)
            z = np.load(out)
            self.assertEqual(str(z["parser"]), "llm")
            self.assertEqual(str(z["part_texts"][4]), "kick with the left leg")
            path, headers, body = srv.requests[0]
            self.assertEqual(path, "/v1/chat/completions")
            self.assertEqual(headers.get("Authorization"), "Bearer tok")
            self.assertEqual(body["model"], "m")
            self.assertEqual(body["response_format"]["type"], "json_object")
        finally:
            srv.close()

    def test_llm_answer_checked_against_inventory(self):
        off = answer(head="the quarterly tax report")
        srv = FakeLlm([(200, completion(json.dumps(off))), (200, completion(json.dumps(answer())))])
        try:
            r = run(["kick", "--llm", srv.url, "--model", "m", "-o", "-", "--json", "--retries", "1"])
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertEqual(len(srv.requests), 2)
            self.assertIn("matches no action of the inventory", json.dumps(srv.requests[1]))
        finally:
            srv.close()

    def test_llm_invalid_then_valid_is_retried(self):
        bad = answer()
        del bad["torso"]
        srv = FakeLlm([(200, completion("nope")), (200, completion(json.dumps(bad))),
                       (200, completion(json.dumps(answer())))])
        try:
            r = run(["kick", "--llm", srv.url + "/v1/chat/completions", "--model", "m", "-o", "-", "--json"])
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertEqual(json.loads(r.stdout)["parser"], "llm")
            self.assertEqual(len(srv.requests), 3)
        finally:
            srv.close()

    def test_llm_fallback(self):
        srv = FakeLlm([(500, "boom")] * 3)
        try:
            r = run(["raise both arms", "--llm", srv.url, "--model", "m", "--llm-fallback",
                     "-o", "-", "--json"])
            self.assertEqual(r.returncode, 0, r.stderr)
            j = json.loads(r.stdout)
            self.assertEqual(j["parser"], "meaning")
            self.assertEqual(j["part_texts"][1], "raise the left arm")
            self.assertIn(b"using the meaning parser", r.stderr)
            self.assertIn(b"HTTP 500", r.stderr)
        finally:
            srv.close()


class Bad(Base):
    def test_usage_errors_exit_2(self):
        for args in [[], ["x", "--text-file", "f"], ["x", "--model", "m"], ["x", "--llm", "http://h:1"],
                     ["x", "--llm-fallback"], ["x", "--llm", "http://h:1", "--model", "m", "--timeout", "0"],
                     ["--bogus"]]:
            r = run(args)
            self.assertEqual(r.returncode, 2, (args, r.stderr))

    def test_empty_prompt(self):
        out = os.path.join(self.d, "e.npz")
        self.assert_one_line_error(run(["   ", "-o", out]), 1, "empty prompt")
        self.assertFalse(os.path.exists(out))
        self.assert_one_line_error(run(["-", "-o", out], stdin=b"\n \n"), 1, "no prompt")
        self.assert_one_line_error(run([",.;", "-o", out]), 1, "empty prompt (',.;' has no words)")
        # In a prompt file, the line is named and nothing is written.
        prompts = os.path.join(self.d, "p.txt")
        with open(prompts, "w") as f:
            f.write("a person waves\n# a comment\n...\n")
        self.assert_one_line_error(run(["--text-file", prompts, "-o", out]), 1, prompts + ": line 3",
                                   "has no words")
        self.assertFalse(os.path.exists(out))

    def test_invalid_utf8(self):
        r = run(["-", "-o", os.path.join(self.d, "o.npz")], stdin=b"a person waves\n\xff\xfe kicks\n")
        self.assert_one_line_error(r, 1, "-: line 2 is not valid UTF-8")

    def test_unreadable_text_file(self):
        missing = os.path.join(self.d, "missing.txt")
        out = os.path.join(self.d, "o.npz")
        self.assert_one_line_error(run(["--text-file", missing, "-o", out]), 1, missing)
        self.assert_one_line_error(run(["--text-file", self.d, "-o", os.path.join(self.d, "o.npz")]), 1)

    def test_bad_url(self):
        r = run(["kick", "--llm", "ftp://x", "--model", "m"])
        self.assert_one_line_error(r, 1, "ftp://x", "unsupported scheme 'ftp'")
        r = run(["kick", "--llm", "localhost:8080", "--model", "m"])
        self.assert_one_line_error(r, 1, "localhost:8080", "not a URL")
        # https is spoken (lib/net on libcurl): a closed loopback port fails on the connection, not the scheme.
        s = socket.socket()
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
        s.close()
        r = run(["kick", "--llm", "https://127.0.0.1:%d" % port, "--model", "m", "--timeout", "5"])
        self.assert_one_line_error(r, 1, "connection refused")

    def test_connection_refused(self):
        s = socket.socket()
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
        s.close()
        url = "http://127.0.0.1:%d" % port
        r = run(["kick", "--llm", url, "--model", "m", "-o", os.path.join(self.d, "o.npz")])
        self.assert_one_line_error(r, 1, url, "connection refused")
        self.assertFalse(os.path.exists(os.path.join(self.d, "o.npz")))

    def test_server_garbage(self):
        srv = FakeLlm([(200, "<html>garbage</html>")] * 3)
        try:
            r = run(["kick", "--llm", srv.url, "--model", "m", "-o", os.path.join(self.d, "o.npz")])
            self.assert_one_line_error(r, 1, srv.url, "not a chat completion", "after 3 attempts")
            self.assertEqual(len(srv.requests), 3)
        finally:
            srv.close()

    def test_schema_invalid_answers(self):
        srv = FakeLlm([(200, completion(json.dumps(answer(head=""))))] * 2)
        try:
            r = run(["kick", "--llm", srv.url, "--model", "m", "--retries", "1", "-o", "-"])
            self.assert_one_line_error(r, 1, "key 'head' is empty")
            self.assertEqual(r.stdout, b"")
        finally:
            srv.close()

    def test_error_statuses(self):
        srv = FakeLlm([(401, '{"error": "bad key"}'), (500, "boom"), (500, "boom"), (500, "boom")])
        try:
            r = run(["kick", "--llm", srv.url, "--model", "m"])
            self.assert_one_line_error(r, 1, "HTTP 401")
            self.assertEqual(len(srv.requests), 1)  # 4xx is not retried
            r = run(["kick", "--llm", srv.url, "--model", "m", "-o", os.path.join(self.d, "o.npz")])
            self.assert_one_line_error(r, 1, "HTTP 500", "after 3 attempts")
        finally:
            srv.close()

    def test_server_timeout(self):
        # The server never answers, so only partparse's own deadline can end the run: --timeout 1 must give up
        # within the bound plus a generous margin for a loaded machine (a bound, not a speed), exit 1 with one
        # line naming the timeout, not retry (each retry would cost another full timeout) and write nothing.
        srv = FakeLlm(["silent"])
        try:
            out = os.path.join(self.d, "o.npz")
            t0 = time.monotonic()
            try:
                r = run(["kick", "--llm", srv.url, "--model", "m", "--timeout", "1", "-o", out], timeout=10)
            except subprocess.TimeoutExpired:
                self.fail("partparse --timeout 1 still waited on a silent server after 10 s")
            self.assertLess(time.monotonic() - t0, 10)
            self.assert_one_line_error(r, 1, srv.url, "timed out")
            self.assertEqual(len(srv.requests), 1)
            self.assertFalse(os.path.exists(out))
        finally:
            srv.close()

    def test_missing_api_key_variable(self):
        r = run(["kick", "--llm", "http://127.0.0.1:1", "--model", "m", "--api-key-env", "GH_SURELY_UNSET"])
        self.assert_one_line_error(r, 1, "$GH_SURELY_UNSET is not set")

    def test_unwritable_output(self):
        r = run(["kick", "-o", os.path.join(self.d, "nodir", "o.npz")])
        self.assertEqual(r.returncode, 1, r.stderr)

    def test_bad_motion_head(self):
        missing = os.path.join(self.d, "none_here.safetensors")
        self.assert_one_line_error(run(["kick", "--motion-head", missing, "-o", "-"]), 1, missing)
        bad = os.path.join(self.d, "head.safetensors")
        write(bad, b"\x10\x00\x00\x00\x00\x00\x00\x00{\"w1\": 3}      ")
        self.assert_one_line_error(run(["kick", "--motion-head", bad, "-o", "-"]), 1, bad)
        self.assertFalse(os.path.exists(os.path.join(self.d, "parts.npz")))

    def test_bad_lexicon(self):
        lex = os.path.join(self.d, "lex.json")
        write(lex, "{not json")
        self.assert_one_line_error(run(["kick", "--lexicon", lex, "-o", "-"]), 1, lex)


if __name__ == "__main__":
    cli_main.main(["BIN"])
