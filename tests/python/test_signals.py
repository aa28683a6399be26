"""The libraries install no signal handlers: the process's caught and ignored
signal sets (/proc/self/status) are the same before `import deepref` and after
reading, flattening and rendering, so Ctrl-C in Python stays Python's."""

import subprocess
import sys
import os

from conftest import SOURCE_DIR

SCRIPT = r"""
import signal, sys, tempfile, os
# Signals 32 and 33 are glibc's own (thread cancellation and setxid, below SIGRTMIN = 34): glibc
# installs them when a process starts threads. Every signal a program can use is compared.
GLIBC_RESERVED = (1 << 31) | (1 << 32)
def sigsets():
    fields = dict(l.split(":", 1) for l in open("/proc/self/status") if ":" in l)
    return tuple(int(fields[k], 16) & ~GLIBC_RESERVED for k in ("SigCgt", "SigIgn"))
before = sigsets()
import deepref
img = deepref.testcase("volumes")
deepref.flatten(img); deepref.flatten(img, subpixels=True); deepref.merge([img, img], tidy=True)
with tempfile.TemporaryDirectory() as d:
    deepref.render(sys.argv[1], output=os.path.join(d, "s.exr"), resolution=(16, 16))
after = sigsets()
print([hex(v) for v in before], [hex(v) for v in after])
assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
sys.exit(0 if before == after else 1)
"""


def test_no_signal_handlers_installed():
    r = subprocess.run([sys.executable, "-c", SCRIPT, str(SOURCE_DIR / "scenes" / "overlap_b.json")],
                       capture_output=True, text=True, env=os.environ)
    assert r.returncode == 0, r.stdout + r.stderr
