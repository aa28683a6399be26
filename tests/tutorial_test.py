#!/usr/bin/env python3
"""TutorialPictures: reruns tools/tutorial.sh into a scratch folder and checks that
docs/images/tutorial/ holds exactly the pictures it makes, byte for byte; that every
picture docs/tutorial.md shows is one of them, with the command that made it written
under it; and that every explorer page the tutorial links was written.

usage: tutorial_test.py --deepref BIN --source DIR --work DIR
"""
import filecmp
import os
import re
import shutil
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from explore_support import script_parser, skip_without_oiiotool  # noqa: E402


def main():
    a = script_parser().parse_args()
    if skip_without_oiiotool():
        return 77
    shutil.rmtree(a.work, ignore_errors=True)
    out, images = os.path.join(a.work, "out"), os.path.join(a.work, "images")
    env = dict(os.environ, DEEPREF=a.deepref, TUTORIAL_IMAGES=images)
    subprocess.run([os.path.join(a.source, "tools", "tutorial.sh"), out], env=env, check=True)
    failures = []
    committed_dir = os.path.join(a.source, "docs", "images", "tutorial")
    made = sorted(os.listdir(images))
    committed = sorted(os.listdir(committed_dir))
    if made != committed:
        failures.append("pictures differ: made %s, committed %s" % (sorted(set(made) - set(committed)),
                                                                     sorted(set(committed) - set(made))))
    for name in sorted(set(made) & set(committed)):
        if not filecmp.cmp(os.path.join(images, name), os.path.join(committed_dir, name), shallow=False):
            failures.append("%s: the committed picture is not what tools/tutorial.sh makes" % name)
    commands = dict(line.rstrip("\n").split("\t", 1) for line in open(os.path.join(out, "pictures.tsv")))
    text = open(os.path.join(a.source, "docs", "tutorial.md")).read()
    lines = text.splitlines()
    shown = set()
    for i, line in enumerate(lines):
        for m in re.finditer(r"!\[.*?\]\(images/tutorial/([^)]+)\)", line):
            name = m.group(1)
            shown.add(name)
            below = next((l for l in lines[i + 1:] if l.strip()), "")
            want = "`%s`" % commands.get(name, "?")
            if name not in commands:
                failures.append("tutorial.md shows %s, which tools/tutorial.sh does not make" % name)
            elif below.strip() != want:
                failures.append("%s: the line under it is %r, the script ran %r" % (name, below.strip(), want))
    for name in sorted(set(commands) - shown):
        failures.append("tools/tutorial.sh makes %s, which tutorial.md does not show" % name)
    pages = re.findall(r"\]\(\.\./out/tutorial/pages/([^)]+)\)", text)
    if not pages:
        failures.append("tutorial.md links no explorer page")
    for p in pages:
        if not os.path.isfile(os.path.join(out, "pages", p)):
            failures.append("tutorial.md links pages/%s, which the script did not write" % p)
    for f in failures:
        print("FAIL: " + f)
    print("tutorial: %d pictures, %d pages, %d failures" % (len(made), len(pages), len(failures)))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
