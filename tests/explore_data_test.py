#!/usr/bin/env python3
"""ExploreData: the data behind an explorer page, without a browser. Runs
`deepref explore` on every contract case, a merged holdout and a demo render crop,
reads data.js and checks every pixel of every file against `deepref inspect` (sample
count, depths, RGBA, ids and AOVs, flags in words, mask words, exact and legacy
flattened values, character for character) and every subpixel against the masks
inspect draws and the values of `deepref flatten --subpixels`; each sample's shares
must add up to the flattened value. The browser test (ExploreBrowser) checks that
the page shows these strings.

usage: explore_data_test.py --deepref BIN --source DIR --work DIR
"""
import json
import os
import shutil
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from explore_support import inspect, run, script_parser, skip_without_oiiotool, subpixel_values  # noqa: E402

GROUP_DIGITS = "0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz+/"
failures = []


def check(ok, message):
    if not ok:
        failures.append(message)
        print("FAIL: " + message)


def main():
    a = script_parser().parse_args()
    if skip_without_oiiotool():
        return 77
    d, w = a.deepref, a.work
    shutil.rmtree(w, ignore_errors=True)
    os.makedirs(w)
    run([d, "testcase", "--all", "cases"], cwd=w)
    run([d, "holdout", "cases/overlapB.deep.exr", "--by", "cases/matteleft.deep.exr", "-o", "held.exr"], cwd=w)
    run([d, "render", os.path.join(a.source, "scenes", "demo.json"), "--resolution", "64x36", "--threads", "2",
         "-o", "demo.exr"], cwd=w)
    pages = [(sorted("cases/" + f for f in os.listdir(os.path.join(w, "cases")) if f.endswith(".exr")) + ["held.exr"],
              []),
             (["demo.exr"], ["--crop", "24,12,35,21"])]
    pixels = 0
    for inputs, extra in pages:
        out = os.path.join(w, "page")
        run([d, "explore", *inputs, *extra, "-o", out], cwd=w)
        text = open(os.path.join(out, "data.js")).read()
        check(text.startswith("window.DEEPREF_EXPLORE = ") and text.endswith(";\n"), "data.js is not one assignment")
        check("<" not in text, "data.js holds a raw '<'")
        data = json.loads(text[len("window.DEEPREF_EXPLORE = "):-2])
        R = data["region"]
        for f, path in enumerate(inputs):
            sub = subpixel_values(d, os.path.join(w, path), w)
            for i, raw in enumerate(data["files"][f]["pixels"]):
                x, y = R["x0"] + i % R["width"], R["y0"] + i // R["width"]
                px = data["emptyPixel"] if raw and raw["n"] == 0 else raw
                where = "%s (%d,%d)" % (path, x, y)
                if px is None:  # outside this file's data window (the region is the union of all)
                    r = subprocess.run([d, "inspect", os.path.join(w, path), str(x), str(y)], capture_output=True,
                                       text=True)
                    check(r.returncode == 1 and "outside the data window" in r.stderr,
                          "%s: no data on the page, but inspect says %s" % (where, r.stdout[:80]))
                    continue
                ins = inspect(d, os.path.join(w, path), x, y)
                pixels += 1
                check(px["n"] == ins["count"], "%s: %d samples, inspect %d" % (where, px["n"], ins["count"]))
                check(px["e"].split(" ") == ins["exact"], "%s: exact %s, inspect %s" % (where, px["e"], ins["exact"]))
                check(px["l"].split(" ") == ins["legacy"], "%s: legacy %s, inspect %s" % (where, px["l"], ins["legacy"]))
                for s, want in zip(px["s"], ins["samples"]):
                    tag = "%s sample %d" % (where, want["index"])
                    depth = "%s  %s  (%s)" % (s["z"], s["zb"], "point" if s["pt"] else "range")
                    check(depth == want["depth"], "%s: depth %s, inspect %s" % (tag, depth, want["depth"]))
                    check(s["rgba"] == want["rgba"], "%s: RGBA %s, inspect %s" % (tag, s["rgba"], want["rgba"]))
                    extra_lines = ["%s %s%s" % (c, v, "" if n is None else " (%s)" % n) for c, v, n in s.get("ids", [])]
                    extra_lines += ["%s %s" % (c, v) for c, v in s.get("aovs", [])]
                    check(extra_lines == want["extra"], "%s: ids/AOVs %s, inspect %s" % (tag, extra_lines, want["extra"]))
                    flags = data["flagText"][str(s["f"])]
                    check(flags == want["flags"], "%s: flags %s, inspect %s" % (tag, flags, want["flags"]))
                    mask = "%s (sp1 0x%s, sp2 0x%s), %s" % (s["m"], s["m"][10:], s["m"][2:10], s["cov"])
                    check(mask == want["mask"], "%s: mask %s, inspect %s" % (tag, mask, want["mask"]))
                for label, key in (("exact", "ce"), ("legacy", "cl")):
                    shares = [s.get(key, s["ce"]).split(" ") for s in px["s"]]
                    total = [sum(float(v[c]) for v in shares) for c in range(4)]
                    flat = [float(v) for v in ins[label][:4]]
                    check(all(abs(t - f) <= 1e-5 * max(1.0, abs(f)) for t, f in zip(total, flat)),
                          "%s: %s shares sum to %s, flattened %s" % (where, label, total, flat))
                for bit in range(64):
                    sx, sy = bit % 8, bit // 8
                    g = px["g"][0 if px["sp"] == "" else GROUP_DIGITS.index(px["sp"][bit])]
                    covering = [s["index"] for s in ins["samples"] if not s["grid"] or s["grid"][7 - sy][sx] == "#"]
                    check(g[0] == covering, "%s subpixel (%d,%d): covered by %s, inspect's masks %s" %
                          (where, sx, sy, g[0], covering))
                    value = [float(v) for v in (px["e"] if g[1] == "=" else g[1]).split(" ")]
                    want = sub[(8 * x + sx, 8 * y + 7 - sy)]
                    check(all(v == t or abs(v - t) <= 2e-9 + 1e-7 * abs(t) for v, t in zip(value, want)),
                          "%s subpixel (%d,%d): %s, flatten --subpixels %s" % (where, sx, sy, value, want))
    print("explore data: %d pixels against inspect, %d failures" % (pixels, len(failures)))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
