"""Checks an external deep flattener against deepref's exact one on the contract's cases.
usage: regress_flattener.py 'CMD {in} {out}'   e.g. 'oiiotool {in} --flatten -o {out}'"""
import os, shlex, subprocess, sys, tempfile
import numpy as np
import deepref

names, bad = deepref.testcase_names(), 0
with tempfile.TemporaryDirectory() as d:
    for name in names:
        src, out = os.path.join(d, name + ".exr"), os.path.join(d, name + ".flat.exr")
        deepref.testcase(name).write(src)
        subprocess.run(shlex.split(sys.argv[1].replace("{in}", src).replace("{out}", out)), check=True,
                       capture_output=True)
        pixels, channels, _ = deepref.read_flat(out)
        theirs = pixels[..., [channels.index(c) for c in "RGBA"]]
        diff = float(np.abs(theirs - deepref.flatten(deepref.testcase(name))).max())
        bad += diff > 1e-5
        print("%-16s %10.6f  %s" % (name, diff, "agrees" if diff <= 1e-5 else "DIFFERS"))
print("%d of %d cases agree within 1e-5" % (len(names) - bad, len(names)))
sys.exit(1 if bad else 0)
