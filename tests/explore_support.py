"""Shared by the script tests (explorer data and browser, tutorial): their common
arguments, running deepref, `deepref inspect` parsed, and the values of
`deepref flatten --subpixels` read back with oiiotool."""
import argparse
import os
import re
import shutil
import subprocess


def script_parser():
    """The arguments every script test takes: --deepref BIN --source DIR --work DIR."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--deepref", required=True)
    ap.add_argument("--source", required=True)
    ap.add_argument("--work", required=True)
    return ap


def skip_without_oiiotool():
    """True (after printing the SKIP line CTest looks for) when oiiotool is missing."""
    if shutil.which("oiiotool"):
        return False
    print("SKIP: oiiotool is not installed (tools/install-deps.sh installs it)")
    return True


def run(cmd, **kw):
    result = subprocess.run(cmd, capture_output=True, text=True, **kw)
    if result.returncode != 0:
        raise RuntimeError("%s failed (%d): %s" % (" ".join(cmd), result.returncode, result.stderr.strip()))
    return result.stdout


# ---------- deepref inspect, parsed ----------

def inspect(deepref, path, x, y):
    text = run([deepref, "inspect", path, str(x), str(y)])
    lines = text.splitlines()
    head = re.match(r"^.* pixel \((-?\d+),(-?\d+)\): (\d+) samples?$", lines[0])
    out = {"count": int(head.group(3)), "samples": []}
    i = 1
    while i < len(lines) and lines[i].startswith("  sample "):
        s = {"index": int(lines[i].split()[1]), "extra": [], "grid": []}
        i += 1
        m = re.match(r"^    Z (\S+)  ZBack (\S+)  \((point|range)\)$", lines[i])
        s["depth"] = "%s  %s  (%s)" % m.groups()
        s["z"] = float(m.group(1))
        i += 1
        s["rgba"] = lines[i][len("    RGBA "):]
        i += 1
        while not lines[i].startswith("    flags  "):
            s["extra"].append(lines[i][4:])
            i += 1
        s["flags"] = lines[i][len("    flags  "):]
        i += 1
        s["mask"] = lines[i][len("    mask   "):]
        i += 1
        while i < len(lines) and lines[i].startswith("      "):
            s["grid"].append(lines[i].strip())
            i += 1
        out["samples"].append(s)
    assert lines[i] == "flattened", lines[i]
    for label, line in (("exact", lines[i + 1]), ("legacy", lines[i + 2])):
        m = re.match(r"^  \w+: +R (\S+)  G (\S+)  B (\S+)  A (\S+)  Z (\S+)$", line)
        out[label] = list(m.groups())
    return out


def subpixel_values(deepref, path, work):
    """(cx, cy) -> [R, G, B, A, Z] of `deepref flatten --subpixels`, read back by oiiotool."""
    exr = os.path.join(work, os.path.basename(path) + ".subpixels.exr")
    run([deepref, "flatten", path, "--subpixels", "-o", exr])
    values = {}
    for line in run(["oiiotool", "--dumpdata", exr]).splitlines():
        m = re.match(r"^\s*Pixel \((-?\d+), (-?\d+)\): (.*)$", line)
        if m:
            values[(int(m.group(1)), int(m.group(2)))] = [float(v) for v in m.group(3).split()]
    return values
