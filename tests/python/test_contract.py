"""The contract's synthetic cases (docs/deep-format.md section 6): flattened from
Python, against the values `deepref testcase --all` writes to expected.json,
which are typed in from the contract (never computed by the flattener)."""

import math

import numpy as np
import pytest

import deepref
from conftest import expected_array, run_cli

import json
import subprocess
import tempfile
import pathlib

# The case names, from the command itself (collected once, at import).
with tempfile.TemporaryDirectory() as _d:
    subprocess.run([str(__import__("conftest").CLI), "testcase", "--all", _d], check=True, capture_output=True)
    CASE_NAMES = [c["name"] for c in json.loads((pathlib.Path(_d) / "expected.json").read_text())["cases"]]


def assert_flat_equal(got, want, atol=1e-6):
    """got (H, W, 5) float32 against want (H, W, 5): RGBA within atol, Z within atol or both infinite."""
    assert got.shape == want.shape
    assert np.allclose(got[..., :4], want[..., :4], atol=atol, rtol=0), (got[..., :4], want[..., :4])
    gz, wz = got[..., 4], want[..., 4]
    assert np.array_equal(np.isinf(gz), np.isinf(wz)), (gz, wz)
    finite = ~np.isinf(wz)
    assert np.allclose(gz[finite], wz[finite], atol=atol, rtol=0)


def test_every_contract_case_is_there():
    assert deepref.testcase_names() == CASE_NAMES
    assert len(CASE_NAMES) == 15


@pytest.mark.parametrize("name", CASE_NAMES)
def test_testcase_flattens_to_the_contract(cases, name):
    entry = cases[1][name]
    img = deepref.testcase(name)
    assert (img.width, img.height) == (entry["width"], entry["height"])
    got = deepref.flatten(img, depth=True)
    assert got.dtype == np.float32 and got.shape == (entry["height"], entry["width"], 5)
    assert_flat_equal(got, expected_array(entry))
    rgba = deepref.flatten(img)
    assert rgba.shape == (entry["height"], entry["width"], 4)
    assert np.array_equal(rgba, got[..., :4])


@pytest.mark.parametrize("name", CASE_NAMES)
def test_file_written_by_the_command_flattens_to_the_contract(cases, name):
    folder, entries = cases
    entry = entries[name]
    img = deepref.read(str(folder / entry["file"]))
    assert_flat_equal(deepref.flatten(img, depth=True), expected_array(entry))


@pytest.mark.parametrize("name", CASE_NAMES)
def test_flatten_pixel_of_each_case(cases, name):
    entry = cases[1][name]
    img = deepref.testcase(name)
    want = expected_array(entry)
    for (x, y) in [(0, 0), (img.width - 1, img.height - 1)]:
        got = deepref.flatten_pixel(img.pixel(x, y), depth=True)
        assert np.allclose(got[:4], want[y, x, :4], atol=1e-6, rtol=0)
        assert (math.isinf(got[4]) and math.isinf(want[y, x, 4])) or abs(got[4] - want[y, x, 4]) < 1e-6


def test_overlap_cases_differ_masked_and_agree_legacy(cases):
    # Section 6: with masks, A gives half red and B half red, half blue; the legacy cases (coverage
    # folded into alpha, no masks) give one and the same purple for both.
    a = deepref.flatten(deepref.testcase("overlapA"))[0, 0]
    b = deepref.flatten(deepref.testcase("overlapB"))[0, 0]
    assert a.tolist() == [0.5, 0.0, 0.0, 0.5] and b.tolist() == [0.5, 0.0, 0.5, 1.0]
    la = deepref.flatten(deepref.testcase("legacyA"))[0, 0]
    lb = deepref.flatten(deepref.testcase("legacyB"))[0, 0]
    assert np.array_equal(la, lb)
    assert np.allclose(la, expected_array(cases[1]["legacyA"])[0, 0, :4], atol=1e-6)


def test_flatten_opendcx_mode_reproduces_opendcx_files():
    """mode="opendcx" against OpenDCX's own flattened files (written by OpenDCX 2.2.2, README
    beside them): hardhard 0.922409534 / 0.0775904059 where the exact flattener gives 0.875 / 0.125,
    and the coloured full matte's colour with alpha 0."""
    from conftest import shared_data
    hard = deepref.read(str(shared_data("opendcx", "hardhard.deep.exr")))
    flat = deepref.flatten(hard, mode="opendcx", depth=True)
    assert flat.shape == (4, 4, 5)
    np.testing.assert_allclose(flat[0, 0], [0.922409534, 0.0, 0.0775904059, 1.0, 1.0], atol=1e-6)
    np.testing.assert_allclose(deepref.flatten(hard)[0, 0], [0.875, 0.0, 0.125, 1.0], atol=1e-6)
    np.testing.assert_allclose(deepref.flatten_pixel(hard.pixel(1, 2), mode="opendcx"),
                               [0.922409534, 0.0, 0.0775904059, 1.0], atol=1e-6)
    matte = deepref.read(str(shared_data("opendcx", "matte_coloured_full.deep.exr")))
    np.testing.assert_allclose(deepref.flatten(matte, mode="opendcx")[3, 3],
                               [0.7998046875, 0.199951171875, 0.199951171875, 0.0], atol=1e-6)
