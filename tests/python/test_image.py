"""DeepImage: reading, the numpy views, building from arrays, writing. Values are
checked against what the deepref command says about the same files."""

import gc
import json

import numpy as np
import pytest

import deepref
from conftest import bits, run_cli, shared_data


def info(path):
    return json.loads(run_cli("info", "--json", path).stdout)


def box(d):
    return (d["minX"], d["minY"], d["maxX"], d["maxY"])


def test_read_agrees_with_deepref_info(cases):
    folder, _ = cases
    for name in ("overlapA", "volumes", "pattern", "legacyB", "mixed"):
        path = folder / (name + ".deep.exr")
        img = deepref.read(str(path))
        meta = info(path)
        assert img.total_samples == meta["samples"]["total"]
        assert img.data_window == box(meta["dataWindow"]) and img.display_window == box(meta["displayWindow"])
        assert sorted(img.channels) == sorted(c["name"] for c in meta["channels"]) or meta["maskChannels"] == ""
        counts = img.sample_counts
        assert counts.shape == (img.height, img.width) and counts.dtype == np.uint32
        assert int(counts.sum()) == img.total_samples
        assert (int(counts.min()), int(counts.max())) == (meta["samples"]["minPerPixel"], meta["samples"]["maxPerPixel"])
        s = img.samples
        assert int((s["mask"] == 0).sum()) == meta["masks"]["empty"]
        assert int((s["mask"] == 2**64 - 1).sum()) == meta["masks"]["full"]
        assert int(((s["flags"] & 1) == 1).sum()) == meta["flags"]["hardSurface"]
        assert float(s["z"].min()) == meta["depth"]["zMin"] and float(s["zback"].max()) == meta["depth"]["zBackMax"]


def test_channels_of_a_masked_file(cases):
    img = deepref.read(str(cases[0] / "overlapA.deep.exr"))
    assert img.channels[:9] == ["R", "G", "B", "A", "Z", "ZBack", "deepabuf.sp1", "deepabuf.sp2", "deepmeta.flags"]
    assert img.aov_channels == [] and img.id_channels == []
    assert img.data_window == (0, 0, 3, 3) and img.display_window == (0, 0, 3, 3)
    assert img.shape == (4, 4)


def test_overlapA_samples_as_the_contract_defines_them(cases):
    # docs/deep-format.md section 6, overlap A: red at depth 1 and blue at depth 2, both on the left half.
    img = deepref.read(str(cases[0] / "overlapA.deep.exr"))
    px = img.pixel(2, 1)
    assert len(px) == 2
    order = np.argsort(px["z"])
    red, blue = px[order[0]], px[order[1]]
    assert (red["z"], red["r"], red["a"]) == (1.0, 1.0, 1.0)
    assert (blue["z"], blue["b"], blue["a"]) == (2.0, 1.0, 1.0)
    assert red["mask"] == blue["mask"] == 0x0F0F0F0F0F0F0F0F


def test_samples_view_is_zero_copy_and_keeps_the_image_alive(cases):
    img = deepref.read(str(cases[0] / "overlapB.deep.exr"))
    view = img.samples
    assert view.dtype == deepref.SAMPLE_DTYPE and view.dtype.itemsize == 40
    assert np.shares_memory(view, img.pixel(1, 1))
    before = deepref.flatten(img)[1, 1].copy()
    start, stop = img.sample_range(1, 1)
    view["r"][start:stop] = 0.0  # edit in place: the image sees it
    after = deepref.flatten(img)[1, 1]
    assert before[0] == 0.5 and after[0] == 0.0
    assert deepref.flatten(img)[0, 0][0] == 0.5  # other pixels untouched
    # The view outlives every other reference to the image.
    samples = deepref.read(str(cases[0] / "overlapB.deep.exr")).samples
    gc.collect()
    assert sorted(samples["z"][:2].tolist()) == [1.0, 2.0]
    counts = deepref.read(str(cases[0] / "overlapB.deep.exr")).sample_counts
    gc.collect()
    assert counts.tolist() == [[2] * 4] * 4
    with pytest.raises(ValueError):
        counts[0, 0] = 7  # read-only: the structure cannot change under the views


def test_table_holds_every_field_with_pixel_coordinates(cases):
    img = deepref.read(str(cases[0] / "pattern.deep.exr"))
    t = img.table()
    assert t.dtype.names[:10] == ("x", "y", "z", "zback", "r", "g", "b", "a", "mask", "flags")
    assert len(t) == img.total_samples
    for field in ("z", "zback", "r", "g", "b", "a", "mask", "flags"):
        assert np.array_equal(bits(t[field]), bits(img.samples[field]))
    first = img.first_sample
    for y in range(img.height):
        for x in range(img.width):
            start, stop = img.sample_range(x, y)
            assert start == first[y, x] and stop - start == img.sample_counts[y, x]
            assert (t["x"][start:stop] == x).all() and (t["y"][start:stop] == y).all()


def test_write_then_read_is_bit_exact_and_the_command_agrees(cases, tmp_path):
    for name in ("overlapA", "volumes", "additive", "pattern"):
        src = cases[0] / (name + ".deep.exr")
        img = deepref.read(str(src))
        out = tmp_path / (name + ".py.exr")
        img.write(str(out))
        back = deepref.read(str(out))
        assert back.data_window == img.data_window and back.display_window == img.display_window
        assert np.array_equal(back.sample_counts, img.sample_counts)
        assert back.samples.tobytes() == img.samples.tobytes()
        r = run_cli("diff", src, out, check=False)
        assert r.returncode == 0, r.stdout + r.stderr


def test_from_arrays_with_aovs_ids_and_windows_round_trips_through_a_file(tmp_path, cli):
    counts = np.array([[1, 0, 2], [0, 3, 1]], dtype=np.uint32)
    n = int(counts.sum())
    dt = [("z", "f4"), ("zback", "f4"), ("r", "f4"), ("g", "f4"), ("b", "f4"), ("a", "f4"), ("mask", "u8"),
          ("flags", "u4"), ("objectid", "u4"), ("N.X", "f4")]
    s = np.zeros(n, dtype=dt)
    s["z"] = np.arange(1, n + 1)
    s["zback"] = s["z"] + 0.5
    s["a"] = 0.5
    s["r"] = 0.25
    s["mask"] = [0x0F0F0F0F0F0F0F0F, 0xFFFFFFFF00000000, 0, 1, 2**64 - 1, 0x8000000000000000, 7][:n]
    s["flags"] = [1, 0, 2, 3, 32772, 0, 1][:n]
    s["objectid"] = np.arange(10, 10 + n)
    s["N.X"] = np.linspace(-1, 1, n)
    img = deepref.DeepImage.from_arrays(counts, s, data_window=(5, 7, 7, 8), display_window=(0, 0, 19, 19),
                                        attributes={"comment": "from numpy"})
    assert img.data_window == (5, 7, 7, 8) and img.display_window == (0, 0, 19, 19)
    assert img.aov_channels == ["N.X"] and img.id_channels == ["objectid"]
    assert img.pixel(5, 7)["z"].tolist() == [1.0]
    assert len(img.pixel(6, 7)) == 0
    assert img.ids[:, 0].tolist() == list(range(10, 10 + n))
    assert np.allclose(img.aovs[:, 0], np.linspace(-1, 1, n))
    path = tmp_path / "arrays.exr"
    img.write(str(path))
    # The command reads what we wrote: pixel (6, 8) holds samples 3..5 (z 4, 5, 6).
    out = cli("inspect", path, 6, 8).stdout
    assert "objectid" in out and "N.X" in out
    back = deepref.read(str(path))
    t = back.table()
    assert t.dtype.names == ("x", "y", "z", "zback", "r", "g", "b", "a", "mask", "flags", "objectid", "N.X")
    for f in ("z", "zback", "r", "a", "mask", "flags", "objectid", "N.X"):
        assert np.array_equal(t[f], s[f]), f
    assert back.attributes["comment"] == "from numpy"
    # The table feeds from_arrays again (x and y are checked, not ignored).
    again = deepref.DeepImage.from_arrays(back.sample_counts, t, data_window=back.data_window,
                                          display_window=back.display_window)
    assert deepref.diff(again, back)["verdict"] == "same"


def test_from_arrays_defaults(tmp_path):
    s = np.zeros(2, dtype=[("z", "f8"), ("r", "f4"), ("g", "f4"), ("b", "f4"), ("a", "f4")])
    s["z"] = [3.0, 1.0]
    s["a"] = 1.0
    s["g"] = 1.0
    img = deepref.DeepImage.from_arrays(np.array([[2]]), s)
    v = img.samples
    assert v["zback"].tolist() == [3.0, 1.0]   # points at z
    assert v["mask"].tolist() == [0, 0] and v["flags"].tolist() == [0, 0]
    assert img.data_window == (0, 0, 0, 0) and img.display_window == (0, 0, 0, 0)
    assert deepref.flatten(img, depth=True)[0, 0].tolist() == [0.0, 1.0, 0.0, 1.0, 1.0]


def test_copy_is_deep(cases):
    img = deepref.read(str(cases[0] / "overlapA.deep.exr"))
    c = img.copy()
    c.samples["a"] = 0.0
    assert img.samples["a"].min() == 1.0


def test_real_file_counts_and_channels(cli):
    path = shared_data("openexr-images", "v2", "LowResLeftView", "Balls.exr")
    img = deepref.read(str(path))
    meta = info(path)
    assert img.total_samples == meta["samples"]["total"]
    assert img.data_window == box(meta["dataWindow"])
    assert int(img.sample_counts.max()) == meta["samples"]["maxPerPixel"]
    assert sorted(img.aov_channels + img.id_channels) == sorted(
        c["name"] for c in meta["channels"] if c["name"] not in ("R", "G", "B", "A", "Z", "ZBack"))


def test_to_legacy_matches_the_command(cases, tmp_path, cli):
    src = cases[0] / "overlapB.deep.exr"
    ours = tmp_path / "legacy.py.exr"
    deepref.to_legacy(deepref.read(str(src))).write(str(ours), masks=False)
    theirs = tmp_path / "legacy.cli.exr"
    cli("legacy", src, "-o", theirs)
    r = cli("diff", ours, theirs, check=False)
    assert r.returncode == 0, r.stdout + r.stderr
    assert info(ours)["maskChannels"] == "" and info(ours)["flagsChannel"] == ""
