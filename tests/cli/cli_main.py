"""The entry point every *_cli_test.py shares, so the case list lives in the test file alone.

    X_cli_test.py --list                print the cases, one `TestCase.test_name` a line (CMake registers one
                                        CTest entry per line at configure time: tests/cli/CMakeLists.txt)
    X_cli_test.py BINARY... [CASE ...]  run the cases (all without any) against the binaries under test
"""
import sys
import unittest


def case_ids(module):
    """`TestCase.test_name` for every test the module defines, in unittest's order."""
    ids = []

    def walk(suite):
        for t in suite:
            if isinstance(t, unittest.TestSuite):
                walk(t)
            else:
                ids.append(t.id().split(".", 1)[1])  # drop the module name

    walk(unittest.defaultTestLoader.loadTestsFromModule(module))
    return ids


def main(binary_globals, verbosity=1):
    """Runs the calling test file: its module globals named in `binary_globals` (e.g. ["BIN"]) get the binary
    paths from the command line, in order; `--list` prints the cases instead."""
    module = sys.modules["__main__"]
    args = sys.argv[1:]
    if args == ["--list"]:
        ids = case_ids(module)
        if not ids:
            sys.exit("%s: no test cases found" % sys.argv[0])
        print("\n".join(ids))
        return
    if len(args) < len(binary_globals) or any(a.startswith("-") for a in args[:len(binary_globals)]):
        sys.exit("usage: %s %s [TestCase.test_name ...] | --list" % (sys.argv[0], " ".join(binary_globals)))
    for name, value in zip(binary_globals, args):
        setattr(module, name, value)
    unittest.main(module=module, argv=[sys.argv[0]] + args[len(binary_globals):], verbosity=verbosity)
