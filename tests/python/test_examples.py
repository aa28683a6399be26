"""examples/python: the pixel plot writes a PNG; the twenty-line regression check
passes our own command as the external flattener and catches oiiotool's
mask-unaware flattening, as `deepref regress` does."""

import os
import subprocess
import sys

import pytest

from conftest import CLI, SOURCE_DIR, have_oiiotool

EXAMPLES = SOURCE_DIR / "examples" / "python"


def run(*args):
    return subprocess.run([sys.executable] + [str(a) for a in args], capture_output=True, text=True,
                          env=dict(os.environ, MPLBACKEND="Agg"))


def test_plot_pixel_writes_a_png(cases, tmp_path):
    out = tmp_path / "pixel.png"
    r = run(EXAMPLES / "plot_pixel.py", cases[0] / "volumes.deep.exr", 1, 1, "-o", out)
    assert r.returncode == 0, r.stdout + r.stderr
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
    r = run(EXAMPLES / "plot_pixel.py", "--testcase", "overlapB", 0, 0, "-o", tmp_path / "b.png")
    assert r.returncode == 0, r.stdout + r.stderr


def test_plot_pixel_of_a_render(renders, tmp_path):
    r = run(EXAMPLES / "plot_pixel.py", renders["demo"], 32, 18, "-o", tmp_path / "demo.png")
    assert r.returncode == 0, r.stdout + r.stderr


def test_regression_check_accepts_our_flattener():
    r = run(EXAMPLES / "regress_flattener.py", "%s flatten {in} -o {out}" % CLI)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "15 of 15 cases agree" in r.stdout


@pytest.mark.skipif(not have_oiiotool(), reason="oiiotool (openimageio-tools) not installed")
def test_regression_check_catches_a_plain_over():
    r = run(EXAMPLES / "regress_flattener.py", "oiiotool {in} --flatten -o {out}")
    assert r.returncode == 1, r.stdout + r.stderr
    lines = {l.split()[0]: l for l in r.stdout.splitlines() if l.strip()}
    assert "DIFFERS" in lines["overlapA"] and "0.500000" in lines["overlapA"]   # the README's regress table
    assert "agrees" in lines["legacyA"] and "agrees" in lines["additiveflags0"]
