"""deepref.render(): the same files as `deepref render` with the same settings,
the report as a dict, progress, the GIL released while tracing, Ctrl-C."""

import json
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import deepref
from conftest import SOURCE_DIR, run_cli

SCENE = str(SOURCE_DIR / "scenes" / "overlap_b.json")


def test_render_matches_the_command(tmp_path):
    ours = tmp_path / "py.deep.exr"
    report = deepref.render(SCENE, output=str(ours), resolution=(40, 30), threads=2, seed=3)
    theirs = tmp_path / "cli.deep.exr"
    run_cli("render", SCENE, "-o", theirs, "--resolution", "40x30", "--threads", "2", "--seed", "3", "--quiet")
    r = run_cli("diff", ours, theirs, check=False)
    assert r.returncode == 0, r.stdout + r.stderr
    # The same header attributes (deepref/version, scene, camera, renderSettings, fingerprint),
    # so the same bytes: deep and beauty files both.
    assert ours.read_bytes() == theirs.read_bytes()
    assert (tmp_path / "py.beauty.exr").read_bytes() == (tmp_path / "cli.beauty.exr").read_bytes()
    # The beauty and report beside the deep file, as the command names them.
    assert report["outputs"] == {"deep": str(ours), "beauty": str(tmp_path / "py.beauty.exr"),
                                 "report": str(tmp_path / "py.report.json")}
    ours_beauty, channels, _ = deepref.read_flat(report["outputs"]["beauty"])
    theirs_beauty, theirs_channels, _ = deepref.read_flat(str(tmp_path / "cli.beauty.exr"))
    assert channels == theirs_channels and np.array_equal(ours_beauty, theirs_beauty)
    ours_beauty = ours_beauty[..., [channels.index(c) for c in ("R", "G", "B", "A")]]
    cli_report = json.loads((tmp_path / "cli.report.json").read_text())
    assert set(report) == set(cli_report)
    for key in ("resolution", "raysPerCell", "shading", "seed", "fragments", "deepSamples", "samplesPerPixel",
                "triangles", "clustering", "integrity"):
        assert report[key] == cli_report[key], key
    assert json.loads((tmp_path / "py.report.json").read_text())["deepSamples"] == report["deepSamples"]
    # What render wrote is what read and flatten give (integrity: flatten(deep) vs the beauty).
    flat = deepref.flatten(deepref.read(str(ours)))
    assert np.abs(flat - ours_beauty).max() == pytest.approx(report["integrity"]["maxAbs"], abs=1e-6)


def test_render_settings_and_legacy_output(tmp_path):
    report = deepref.render(str(SOURCE_DIR / "scenes" / "demo.json"), output=str(tmp_path / "d.exr"),
                            beauty=str(tmp_path / "b.exr"), report=str(tmp_path / "r.json"),
                            legacy=str(tmp_path / "l.exr"), resolution="32x18", cluster=False, shading="unlit",
                            spp_per_cell=2)
    assert report["resolution"] == [32, 18] and report["raysPerCell"] == 2 and report["shading"] == "unlit"
    assert report["clustering"]["enabled"] is False
    assert report["outputs"]["legacy"] == str(tmp_path / "l.exr")
    run_cli("render", SOURCE_DIR / "scenes" / "demo.json", "-o", tmp_path / "c.exr", "--resolution", "32x18",
            "--no-cluster", "--shading", "unlit", "--spp-per-cell", "2", "--quiet")
    cli_report = json.loads((tmp_path / "c.report.json").read_text())
    assert report["deepSamples"] == cli_report["deepSamples"] and report["fragments"] == cli_report["fragments"]
    assert run_cli("diff", tmp_path / "d.exr", tmp_path / "c.exr", check=False).returncode == 0
    theirs = tmp_path / "l.cli.exr"
    run_cli("legacy", tmp_path / "d.exr", "-o", theirs)
    assert run_cli("diff", tmp_path / "l.exr", theirs, check=False).returncode == 0


def test_bound_motion_and_culling_keywords_match_the_flags(tmp_path):
    scene = str(SOURCE_DIR / "scenes" / "demo.json")
    report = deepref.render(scene, output=str(tmp_path / "k.exr"), resolution=(32, 18), max_error=1e-4,
                            depth_band=0.01, motion_segments=2, cull_back_faces=False)
    run_cli("render", scene, "-o", tmp_path / "c.exr", "--resolution", "32x18", "--max-error", "1e-4",
            "--depth-band", "0.01", "--motion-segments", "2", "--no-cull-back-faces", "--quiet")
    assert (tmp_path / "k.exr").read_bytes() == (tmp_path / "c.exr").read_bytes()
    assert report["motionSegments"] == 2 and report["cullBackFaces"] is False
    with pytest.raises(ValueError, match="max_error"):
        deepref.render(scene, output=str(tmp_path / "bad.exr"), max_error=2.0)
    with pytest.raises(ValueError, match="motion_segments"):
        deepref.render(scene, output=str(tmp_path / "bad.exr"), motion_segments=0)


def test_progress_callback_and_bar(tmp_path, capsys):
    lines = []
    deepref.render(SCENE, output=str(tmp_path / "p.exr"), resolution=(64, 64), progress=lines.append)
    assert lines and lines[-1].startswith("render: 100% (16/16 tiles)")
    deepref.render(SCENE, output=str(tmp_path / "q.exr"), resolution=(64, 64), progress=True)
    err = capsys.readouterr().err
    assert "16/16 tiles" in err


def test_callback_exception_propagates_and_leaves_no_deep_file(tmp_path):
    def boom(line):
        raise RuntimeError("stop here")

    with pytest.raises(RuntimeError, match="stop here"):
        deepref.render(SCENE, output=str(tmp_path / "x.exr"), resolution=(64, 64), progress=boom)
    assert not (tmp_path / "x.exr").exists()


def test_gil_is_released_while_tracing(tmp_path):
    ticks = []
    done = threading.Event()

    def count():
        while not done.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    try:
        start = time.perf_counter()
        report = deepref.render(str(SOURCE_DIR / "scenes" / "demo.json"), output=str(tmp_path / "g.exr"),
                                resolution=(160, 90), threads=1)
        end = time.perf_counter()
    finally:
        done.set()
        t.join()
    during = [x for x in ticks if start < x < end]
    # With the GIL held the counter would stall for the whole trace.
    assert report["seconds"]["trace"] > 0.05
    assert len(during) > 0.3 * (end - start) / 0.002, (len(during), end - start)


CTRL_C = r"""
import os, signal, sys, threading, time
import deepref
out = sys.argv[2]
threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
start = time.perf_counter()
try:
    deepref.render(sys.argv[1], output=out, resolution=(1280, 720), threads=1)
except KeyboardInterrupt:
    print("interrupted after %.2f s" % (time.perf_counter() - start))
    sys.exit(0 if not os.path.exists(out) else 2)
print("the render finished before Ctrl-C arrived")
sys.exit(3)
"""


def test_ctrl_c_stops_a_render(tmp_path):
    # In a child process, so that a late SIGINT can never reach pytest itself.
    out = tmp_path / "c.exr"
    r = subprocess.run([sys.executable, "-c", CTRL_C, str(SOURCE_DIR / "scenes" / "demo.json"), str(out)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "interrupted" in r.stdout
    assert not out.exists()


@pytest.mark.parametrize("camera, flag", [(1, "1"), ("main", "main"), ("lens", "lens")])
def test_camera_by_index_node_or_name_as_the_command_chooses_it(tmp_path, camera, flag):
    scene = SOURCE_DIR / "tests" / "data" / "scenes" / "camera_nodes.gltf"
    report = deepref.render(str(scene), output=str(tmp_path / "py.exr"), resolution=(24, 16), camera=camera)
    run_cli("render", scene, "-o", tmp_path / "cli.exr", "--resolution", "24x16", "--camera", flag, "--quiet")
    cli_report = json.loads((tmp_path / "cli.report.json").read_text())
    assert report["camera"] == cli_report["camera"]
    assert run_cli("diff", tmp_path / "py.exr", tmp_path / "cli.exr", check=False).returncode == 0
