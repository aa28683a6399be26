"""The bindings against the deepref command on the same inputs: flattening
(exact, legacy, per subpixel) of contract cases, shipped scenes rendered small
and real files, read back with deepref's flat reader and with OpenImageIO's
oiiotool; merge, holdout, diff and validate against their commands."""

import re

import numpy as np
import pytest

import deepref
from conftest import bits, have_oiiotool, run_cli, shared_data


def cli_flatten(cli, src, tmp_path, *flags):
    out = tmp_path / ("flat%d.exr" % len(list(tmp_path.glob("flat*.exr"))))
    cli("flatten", src, "-o", out, *flags)
    pixels, channels, window = deepref.read_flat(str(out))
    assert sorted(channels) == ["A", "B", "G", "R", "Z"]
    return np.ascontiguousarray(pixels[..., [channels.index(c) for c in ("R", "G", "B", "A", "Z")]]), window, out


def assert_same_bits(ours, theirs):
    assert ours.shape == theirs.shape
    assert np.array_equal(bits(ours), bits(theirs)), np.abs(ours - theirs).max()


@pytest.mark.parametrize("scene", ["overlap_b", "demo", "volume_object"])
@pytest.mark.parametrize("mode", ["exact", "legacy"])
def test_flatten_of_shipped_scenes_matches_deepref_flatten(renders, tmp_path, cli, scene, mode):
    img = deepref.read(str(renders[scene]))
    theirs, window, _ = cli_flatten(cli, renders[scene], tmp_path, *(["--legacy"] if mode == "legacy" else []))
    assert window == img.data_window
    ours = deepref.flatten(img, mode=mode, depth=True)
    assert_same_bits(np.ascontiguousarray(ours), theirs)
    assert ours[..., 3].max() > 0.5  # the render shows something


@pytest.mark.parametrize("name", ["overlapA", "overlapB", "volumes", "pattern", "matteleft", "mixed"])
def test_subpixel_flatten_matches_deepref_flatten_subpixels(cases, tmp_path, cli, name):
    src = cases[0] / (name + ".deep.exr")
    img = deepref.read(str(src))
    theirs, window, _ = cli_flatten(cli, src, tmp_path, "--subpixels")
    ours = deepref.flatten(img, subpixels=True, depth=True)
    assert ours.shape == (8 * img.height, 8 * img.width, 5)
    assert_same_bits(np.ascontiguousarray(ours), theirs)
    # The mean of a pixel's 64 cells is its flattened value (exact case values here).
    rgba = deepref.flatten(img)
    cells = ours[:8, :8, :4].reshape(64, 4).mean(axis=0)
    assert np.allclose(cells, rgba[0, 0], atol=1e-6)


def test_subpixels_of_a_render(renders, tmp_path, cli):
    theirs, _, _ = cli_flatten(cli, renders["overlap_b"], tmp_path, "--subpixels")
    assert_same_bits(np.ascontiguousarray(deepref.flatten(deepref.read(str(renders["overlap_b"])), subpixels=True,
                                                          depth=True)), theirs)


@pytest.mark.skipif(not have_oiiotool(), reason="oiiotool (openimageio-tools) not installed")
def test_flatten_agrees_with_the_command_output_read_by_oiiotool(renders, tmp_path, cli):
    src = renders["overlap_b"]
    _, _, flat = cli_flatten(cli, src, tmp_path)
    import subprocess
    dump = subprocess.run(["oiiotool", "--dumpdata", str(flat)], capture_output=True, text=True, check=True).stdout
    values = {}
    for m in re.finditer(r"Pixel \(\s*(\d+),\s*(\d+)\):\s*([-\deE.+ infa]+)", dump):
        values[(int(m.group(1)), int(m.group(2)))] = [float(v) for v in m.group(3).split()]
    ours = deepref.flatten(deepref.read(str(src)), depth=True)
    assert len(values) == ours.shape[0] * ours.shape[1]
    worst = max(abs(values[(x, y)][c] - ours[y, x, c]) for (x, y) in values for c in range(4))
    assert worst < 1e-6   # oiiotool prints about seven significant digits


def test_real_file_flatten_matches(tmp_path, cli):
    src = shared_data("synthetic", "tricky_5x1.exr")
    theirs, _, _ = cli_flatten(cli, src, tmp_path)
    assert_same_bits(np.ascontiguousarray(deepref.flatten(deepref.read(str(src)), depth=True)), theirs)
    balls = shared_data("openexr-images", "v2", "LowResLeftView", "Balls.exr")
    theirs, _, _ = cli_flatten(cli, balls, tmp_path)
    assert_same_bits(np.ascontiguousarray(deepref.flatten(deepref.read(str(balls)), depth=True)), theirs)


@pytest.mark.parametrize("tidy", [False, True])
def test_merge_matches_deepref_merge(cases, renders, tmp_path, cli, tidy):
    inputs = [cases[0] / "overlapA.deep.exr", cases[0] / "volumes.deep.exr", cases[0] / "matteleft.deep.exr"]
    ours = tmp_path / "merged.py.exr"
    deepref.merge([deepref.read(str(p)) for p in inputs], tidy=tidy).write(str(ours))
    theirs = tmp_path / "merged.cli.exr"
    cli("merge", *inputs, "-o", theirs, *(["--tidy"] if tidy else []))
    r = cli("diff", ours, theirs, check=False)
    assert r.returncode == 0, r.stdout
    a, b = renders["demo"], renders["volume_object"]  # different windows and channels
    merged = deepref.merge([deepref.read(str(a)), deepref.read(str(b))], tidy=tidy)
    merged.write(str(ours))
    cli("merge", a, b, "-o", theirs, *(["--tidy"] if tidy else []))
    assert cli("diff", ours, theirs, check=False).returncode == 0


@pytest.mark.parametrize("destructive", [False, True])
def test_holdout_matches_deepref_holdout(cases, tmp_path, cli, destructive):
    src, by = cases[0] / "overlapB.deep.exr", cases[0] / "matteleft.deep.exr"
    ours = tmp_path / "held.py.exr"
    deepref.holdout(deepref.read(str(src)), deepref.read(str(by)), destructive=destructive).write(str(ours))
    theirs = tmp_path / "held.cli.exr"
    cli("holdout", src, "--by", by, "-o", theirs, *(["--destructive"] if destructive else []))
    r = cli("diff", ours, theirs, check=False)
    assert r.returncode == 0, r.stdout


def parse_diff(text):
    return {
        "max_abs": float(re.search(r"max abs diff: (\S+)", text).group(1)),
        "mean_abs": float(re.search(r"mean abs diff: (\S+)", text).group(1)),
        "differing": int(re.search(r"differing: (\d+)", text).group(1)),
        "verdict": text.strip().splitlines()[-1].split()[0],  # "FAILURE (structural difference)"
    }


@pytest.mark.parametrize("flat", [False, True])
@pytest.mark.parametrize("pair", [("overlapA", "overlapB"), ("volumes", "logsplit"), ("overlapA", "overlapA")])
def test_diff_matches_deepref_diff(cases, cli, flat, pair):
    a, b = (cases[0] / (n + ".deep.exr") for n in pair)
    r = cli("diff", *(["--flat"] if flat else []), a, b, check=False)
    want = parse_diff(r.stdout)
    got = deepref.diff(deepref.read(str(a)), deepref.read(str(b)), flat=flat)
    assert got["max_abs"] == pytest.approx(want["max_abs"], rel=1e-5)
    assert got["mean_abs"] == pytest.approx(want["mean_abs"], rel=1e-5)
    assert got["differing_pixels"] == want["differing"]
    assert {"same": "SAME", "warn": "WARNING", "fail": "FAILURE"}[got["verdict"]] == want["verdict"]
    # The command's exit status: 0 same, 1 warning, 2 failure, 3 structural difference.
    assert r.returncode == (3 if got["structural"] else {"same": 0, "warn": 1, "fail": 2}[got["verdict"]])
    assert got["structural"] == (got["mask_mismatches"] + got["flag_mismatches"] + got["count_mismatch_pixels"] > 0)
    assert got["difference"].shape == (4, 4)


def test_validate_matches_deepref_check(cases, tmp_path, cli):
    good = cases[0] / "mixed.deep.exr"
    report = deepref.validate(deepref.read(str(good)))
    assert report["ok"] and report["issue_count"] == 0 and cli("check", good).stdout.startswith("ok:")
    # A damaged image (alpha 2, ZBack before Z, an unknown flag bit) written as a file for the command.
    img = deepref.testcase("volumes").copy()
    s = img.samples
    s["a"][0] = 2.0
    s["zback"][1] = s["z"][1] - 1.0
    s["flags"][5] = 0x10
    path = tmp_path / "bad.exr"
    img.write(str(path))
    r = cli("check", path, "--max", "100", check=False)
    assert r.returncode == 1
    count = int(re.search(r"failed: (\d+) problem", r.stdout).group(1))
    report = deepref.validate(deepref.read(str(path)))
    assert not report["ok"] and report["issue_count"] == count == 3
    listed = [l for l in r.stdout.splitlines() if ": pixel (" in l]
    for issue, line in zip(report["issues"], listed):
        assert issue["message"] in line and "pixel (%d,%d)" % (issue["x"], issue["y"]) in line
