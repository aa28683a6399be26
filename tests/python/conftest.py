"""Shared fixtures of the Python suite: the deepref command (the independent
C++ path every binding is checked against), the contract's cases as the command
writes them, and small renders of shipped scenes.

Run by CTest (tests/python.cmake sets PYTHONPATH, DEEPREF_CLI, DEEPREF_SOURCE_DIR,
DEEPREF_TESTDATA_DIR), or by hand:
    PYTHONPATH=build/python /usr/bin/python3 -m pytest tests/python
"""

import json
import math
import os
import pathlib
import shutil
import subprocess

import numpy as np
import pytest

import deepref

SOURCE_DIR = pathlib.Path(os.environ.get("DEEPREF_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))
TESTDATA_DIR = pathlib.Path(os.environ.get("DEEPREF_TESTDATA_DIR", SOURCE_DIR.parent / "shared" / "testdata"))
CLI = pathlib.Path(os.environ.get("DEEPREF_CLI", SOURCE_DIR / "build" / "tools" / "deepref"))


def pytest_report_header(config):
    # CTEST_FULL_OUTPUT: ctest keeps the whole output of a passing test in its log.
    return ["CTEST_FULL_OUTPUT", "deepref %s from %s" % (deepref.__version__, deepref.__file__),
            "deepref command: %s" % CLI]


def run_cli(*args, check=True):
    """Runs the deepref command; fails the test (with its stderr) on an unexpected exit status."""
    if not CLI.exists():
        pytest.fail("the deepref command is not built: %s" % CLI)
    r = subprocess.run([str(CLI)] + [str(a) for a in args], capture_output=True, text=True)
    if check and r.returncode != 0:
        pytest.fail("deepref %s exited %d:\n%s%s" % (" ".join(map(str, args)), r.returncode, r.stdout, r.stderr))
    return r


@pytest.fixture(scope="session")
def cli():
    return run_cli


@pytest.fixture(scope="session")
def cases(tmp_path_factory):
    """(folder, {name: entry}) from `deepref testcase --all`: NAME.deep.exr and expected.json."""
    folder = tmp_path_factory.mktemp("cases")
    run_cli("testcase", "--all", folder)
    expected = json.loads((folder / "expected.json").read_text())
    return folder, {c["name"]: c for c in expected["cases"]}


def expected_array(entry):
    """The case's expected [R, G, B, A, Z] per pixel as (height, width, 5); null Z (no surface) is +inf."""
    rows = [[math.inf if v is None else v for v in px] for px in entry["expected"]]
    return np.array(rows, dtype=np.float64).reshape(entry["height"], entry["width"], 5)


@pytest.fixture(scope="session")
def renders(tmp_path_factory):
    """Small renders of shipped scenes by `deepref render`: {name: deep file path}."""
    folder = tmp_path_factory.mktemp("renders")
    out = {}
    for name, res in [("overlap_b", "40x30"), ("demo", "64x36"), ("volume_object", "48x36")]:
        path = folder / (name + ".deep.exr")
        run_cli("render", SOURCE_DIR / "scenes" / (name + ".json"), "-o", path, "--resolution", res,
                "--threads", "2", "--quiet")
        out[name] = path
    return out


def shared_data(*parts):
    p = TESTDATA_DIR.joinpath(*parts)
    if not p.exists():
        pytest.skip("test data not present: %s" % p)
    return p


def have_oiiotool():
    return shutil.which("oiiotool") is not None


def bits(a):
    """A float array's bit patterns, so NaN and -0 compare exactly."""
    a = np.ascontiguousarray(a)
    return a.view(np.uint32) if a.dtype == np.float32 else a
