"""Bad input from Python raises a clear exception with the library's message,
one class per kind of error, and never crashes the interpreter."""

import os
import random

import numpy as np
import pytest

import deepref
from conftest import SOURCE_DIR, run_cli

CORE = [("z", "f4"), ("zback", "f4"), ("r", "f4"), ("g", "f4"), ("b", "f4"), ("a", "f4"), ("mask", "u8"),
        ("flags", "u4")]


def samples(n=1, dtype=CORE):
    s = np.zeros(n, dtype=dtype)
    for field in ("z", "zback", "a"):
        if field in s.dtype.names:
            s[field] = 1
    return s


def test_exception_hierarchy():
    for cls in (deepref.ReadError, deepref.WriteError, deepref.ImageError, deepref.RenderError):
        assert issubclass(cls, deepref.Error)
    assert issubclass(deepref.Error, Exception)
    assert issubclass(deepref.MissingFileError, deepref.ReadError)
    assert issubclass(deepref.MissingFileError, FileNotFoundError)


def test_missing_file(tmp_path):
    path = str(tmp_path / "nothing.exr")
    with pytest.raises(deepref.MissingFileError, match="nothing.exr: no such file"):
        deepref.read(path)
    with pytest.raises(FileNotFoundError):
        deepref.read_flat(path)


@pytest.mark.parametrize("cut", [0.1, 0.5, 0.9])
def test_truncated_file(cases, tmp_path, cut):
    data = (cases[0] / "volumes.deep.exr").read_bytes()
    bad = tmp_path / "truncated.exr"
    bad.write_bytes(data[: int(len(data) * cut)])
    with pytest.raises(deepref.ReadError, match="truncated.exr"):
        deepref.read(str(bad))


def test_damaged_files_never_crash(cases, tmp_path):
    data = bytearray((cases[0] / "pattern.deep.exr").read_bytes())
    rng = random.Random(16)
    bad = tmp_path / "damaged.exr"
    raised = 0
    for trial in range(60):
        damaged = bytearray(data)
        for _ in range(rng.randint(1, 8)):
            damaged[rng.randrange(len(damaged))] = rng.randrange(256)
        bad.write_bytes(bytes(damaged))
        try:
            img = deepref.read(str(bad))
            deepref.flatten(img)
            deepref.validate(img)
        except deepref.ReadError as e:
            assert "damaged.exr" in str(e)
            raised += 1
        except deepref.ImageError:
            raised += 1
    assert raised > 0


def test_not_an_exr_and_not_deep(tmp_path, cases, cli):
    junk = tmp_path / "junk.exr"
    junk.write_text("this is not an OpenEXR file\n")
    with pytest.raises(deepref.ReadError, match="junk.exr"):
        deepref.read(str(junk))
    flat = tmp_path / "flat.exr"
    cli("flatten", cases[0] / "overlapA.deep.exr", "-o", flat)
    with pytest.raises(deepref.ReadError, match="flat.exr"):
        deepref.read(str(flat))
    with pytest.raises(deepref.ReadError, match="junk.exr"):
        deepref.read_flat(str(junk))
    empty = tmp_path / "empty.exr"
    empty.write_bytes(b"")
    with pytest.raises(deepref.ReadError, match="empty.exr"):
        deepref.read(str(empty))
    with pytest.raises(deepref.ReadError, match="Is a directory"):
        deepref.read(str(tmp_path))
    with pytest.raises(deepref.ReadError, match="is a deep image"):
        deepref.read_flat(str(cases[0] / "overlapA.deep.exr"))


def test_unknown_part(cases):
    with pytest.raises(deepref.ReadError, match="nopart"):
        deepref.read(str(cases[0] / "overlapA.deep.exr"), part="nopart")
    assert deepref.read(str(cases[0] / "overlapA.deep.exr"), part=0).total_samples == 32


def test_write_into_a_missing_folder_leaves_nothing(tmp_path):
    img = deepref.testcase("overlapA")
    target = tmp_path / "no" / "such" / "dir" / "out.exr"
    with pytest.raises(deepref.WriteError, match="out.exr"):
        img.write(str(target))
    assert not (tmp_path / "no").exists()
    with pytest.raises(ValueError, match="compression"):
        img.write(str(tmp_path / "x.exr"), compression="lzma")
    assert not (tmp_path / "x.exr").exists()


def test_from_arrays_wrong_dtypes():
    counts = np.array([[1]])
    with pytest.raises(TypeError, match="structured"):
        deepref.DeepImage.from_arrays(counts, np.zeros(1, dtype=np.float32))
    with pytest.raises(TypeError, match="structured"):
        deepref.DeepImage.from_arrays(counts, np.zeros((1, 8), dtype=np.float32))
    with pytest.raises(TypeError, match="'z'"):
        deepref.DeepImage.from_arrays(counts, samples(dtype=[("z", "i4")] + CORE[1:]))
    with pytest.raises(TypeError, match="'mask'"):
        deepref.DeepImage.from_arrays(counts, samples(dtype=CORE[:6] + [("mask", "f8"), ("flags", "u4")]))
    with pytest.raises(TypeError, match="'flags'"):
        deepref.DeepImage.from_arrays(counts, samples(dtype=CORE[:7] + [("flags", "f4")]))
    with pytest.raises(TypeError, match="'label'"):
        deepref.DeepImage.from_arrays(counts, samples(dtype=CORE + [("label", "U4")]))
    with pytest.raises(TypeError, match="counts must hold integers"):
        deepref.DeepImage.from_arrays(np.array([[1.0]]), samples())
    with pytest.raises(TypeError):
        deepref.DeepImage.from_arrays([[1]], "samples")
    with pytest.raises(TypeError, match="data_window"):
        deepref.DeepImage.from_arrays(counts, samples(), data_window="0,0,0,0")


def test_from_arrays_wrong_shapes_and_counts():
    with pytest.raises(ValueError, match="2-D"):
        deepref.DeepImage.from_arrays(np.array([1, 1]), samples(2))
    with pytest.raises(ValueError, match="add up to 3 samples but samples holds 2"):
        deepref.DeepImage.from_arrays(np.array([[1, 2]]), samples(2))
    with pytest.raises(ValueError, match="not a sample count"):
        deepref.DeepImage.from_arrays(np.array([[-1, 3]]), samples(2))
    with pytest.raises(ValueError, match="data_window is 3x1 pixels but counts has shape \\(1, 2\\)"):
        deepref.DeepImage.from_arrays(np.array([[1, 1]]), samples(2), data_window=(0, 0, 2, 0))
    with pytest.raises(ValueError, match="four integers"):
        deepref.DeepImage.from_arrays(np.array([[1, 1]]), samples(2), data_window=(0, 0, 1))
    with pytest.raises(ValueError, match="no field 'a'"):
        deepref.DeepImage.from_arrays(np.array([[1]]), samples(dtype=[("z", "f4"), ("r", "f4"), ("g", "f4"),
                                                                       ("b", "f4")]))
    s = samples(2, dtype=CORE + [("x", "i4"), ("y", "i4")])
    s["x"] = [0, 0]
    with pytest.raises(ValueError, match="field 'x' of sample 1 is 0 but counts place it in pixel \\(1, 0\\)"):
        deepref.DeepImage.from_arrays(np.array([[1, 1]]), s)


def test_from_arrays_values_out_of_range():
    s = samples(dtype=CORE[:6] + [("mask", "i8"), ("flags", "u4")])
    s["mask"] = -1
    with pytest.raises(ValueError, match="'mask' value -1 at sample 0 is out of range"):
        deepref.DeepImage.from_arrays(np.array([[1]]), s)
    s = samples()
    s["flags"] = 1 << 24
    with pytest.raises(ValueError, match="'flags' value 16777216"):
        deepref.DeepImage.from_arrays(np.array([[1]]), s)
    s = samples(dtype=CORE + [("objectid", "i8")])
    s["objectid"] = 1 << 32
    with pytest.raises(ValueError, match="'objectid'"):
        deepref.DeepImage.from_arrays(np.array([[1]]), s)


def test_flatten_modes_and_arguments():
    img = deepref.testcase("overlapA")
    with pytest.raises(ValueError, match="does not combine with mode='opendcx'"):
        deepref.flatten(img, mode="opendcx", subpixels=True)
    with pytest.raises(ValueError, match="'exact', 'legacy' or 'opendcx', not 'fast'"):
        deepref.flatten(img, mode="fast")
    with pytest.raises(ValueError, match="use one or the other"):
        deepref.flatten(img, mode="legacy", subpixels=True)
    with pytest.raises(TypeError):
        deepref.flatten("overlapA.exr")
    with pytest.raises(TypeError, match="structured"):
        deepref.flatten_pixel(np.zeros((2, 6), dtype=np.float32))


def test_subpixel_view_too_large():
    img = deepref.DeepImage.from_arrays(np.zeros((513, 512), dtype=np.uint32), samples(0))
    with pytest.raises(deepref.ImageError, match="subpixel view of a 512x513 image"):
        deepref.flatten(img, subpixels=True)


def test_pixel_outside_the_data_window():
    img = deepref.testcase("overlapA")
    with pytest.raises(IndexError, match="pixel \\(4, 0\\) is outside the data window"):
        img.pixel(4, 0)
    with pytest.raises(IndexError):
        img.sample_range(0, -1)


def test_operations_refuse_nan_depths():
    s = samples(1)
    s["z"] = np.nan
    bad = deepref.DeepImage.from_arrays(np.array([[1]]), s)
    with pytest.raises(deepref.ImageError):
        deepref.merge([bad, deepref.testcase("overlapA")])
    with pytest.raises(deepref.ImageError):
        deepref.holdout(deepref.testcase("overlapA"), bad, destructive=True)
    with pytest.raises(deepref.ImageError):
        deepref.diff(bad, bad)
    report = deepref.validate(bad)
    assert not report["ok"] and report["issue_count"] >= 1 and "Z" in report["issues"][0]["message"]
    with pytest.raises(ValueError, match="at least one"):
        deepref.merge([])
    with pytest.raises(TypeError):
        deepref.merge([None])


def test_unknown_testcase_lists_the_names():
    with pytest.raises(ValueError, match="overlapA"):
        deepref.testcase("overlapC")


def test_render_errors(tmp_path):
    with pytest.raises(deepref.MissingFileError):
        deepref.render(str(tmp_path / "none.gltf"))
    settings = tmp_path / "bad.json"
    settings.write_text('{"scene": "%s", "resolutoin": [4, 4]}' % (SOURCE_DIR / "scenes" / "overlap_b.gltf"))
    with pytest.raises(deepref.RenderError, match="resolutoin"):
        deepref.render(str(settings), output=str(tmp_path / "o.exr"))
    broken = SOURCE_DIR / "tests" / "data" / "scenes" / "bad_json.gltf"
    with pytest.raises(deepref.RenderError, match="bad_json.gltf"):
        deepref.render(str(broken), output=str(tmp_path / "o.exr"), resolution=(8, 8))
    scene = str(SOURCE_DIR / "scenes" / "overlap_b.json")
    with pytest.raises(TypeError):
        deepref.render(scene, resolutionn=(8, 8))
    with pytest.raises(ValueError, match="resolution"):
        deepref.render(scene, output=str(tmp_path / "o.exr"), resolution="8by8")
    with pytest.raises(ValueError, match="spp_per_cell"):
        deepref.render(scene, output=str(tmp_path / "o.exr"), spp_per_cell=0)
    with pytest.raises(ValueError, match="shading"):
        deepref.render(scene, output=str(tmp_path / "o.exr"), shading="phong")
    with pytest.raises(deepref.WriteError, match="o.exr"):
        deepref.render(scene, output=str(tmp_path / "missing" / "o.exr"), resolution=(8, 8))
    with pytest.raises(deepref.RenderError, match="camera"):
        deepref.render(scene, output=str(tmp_path / "o.exr"), resolution=(8, 8), camera="nosuchcamera")
    with pytest.raises(TypeError, match="progress"):
        deepref.render(scene, output=str(tmp_path / "o.exr"), progress=3)
    assert not any(tmp_path.glob("*.exr"))
