#!/usr/bin/env python3
"""No function over N lines: clang-tidy's readability-function-size over folders.

  check-function-size.py --source-dir SRC --build-dir BUILD [--max-lines 80]
                         [--clang-tidy clang-tidy-14] [--jobs N] FOLDER...

Runs clang-tidy (only readability-function-size, LineThreshold N) on every .cpp
under SRC/FOLDER (subfolders included), with the flags of BUILD's
compile_commands.json, several files at once. Functions defined in the folders'
headers count too, once each. Prints every function over the limit as
file:line, its name and its length, and exits 1 if there is one, or if a file
could not be checked (not in compile_commands.json, or clang rejects it: a
file clang cannot parse is not measured reliably). clang-tidy counts a
function's lines from the line of its body's `{` to the line of its `}`.

`--self-test DIR` checks the checker: a scratch file with a function of
exactly N lines and one of N + 1, a header with a long inline function that
two files include, and a file clang rejects; exit 0 only if exactly the two
long functions (the header's once) and the broken file are reported.
"""

import argparse
import concurrent.futures
import json
import os
import re
import shutil
import subprocess
import sys
import time

WARNING_RE = re.compile(r"^(.*?):(\d+):\d+: warning: function '(.+?)' exceeds recommended "
                        r"size/complexity thresholds \[readability-function-size\]")
NOTE_RE = re.compile(r"^(.*?):(\d+):\d+: note: (\d+) lines including whitespace and comments")
ERROR_RE = re.compile(r"^(.*?):(\d+):\d+: (?:fatal )?error: (.*)$")


def tidy_command(tidy, build_dir, source_dir, folders, max_lines, path):
    config = json.dumps({
        "Checks": "-*,readability-function-size",
        "CheckOptions": [
            {"key": "readability-function-size.LineThreshold", "value": str(max_lines)},
        ],
    })
    header_filter = "^%s/(%s)/" % (re.escape(os.path.realpath(source_dir)),
                                   "|".join(re.escape(f.strip("/")) for f in folders))
    return [tidy, "-p", build_dir, "--quiet", "--config=" + config,
            "--header-filter=" + header_filter,
            "--extra-arg=-Wno-unknown-warning-option",  # gcc-only warning flags in the database
            "--extra-arg=-w",                           # compiler warnings: not our business here
            path]


def run_one(cmd):
    proc = subprocess.run(cmd, capture_output=True, text=True)
    return proc.returncode, proc.stdout + proc.stderr


def parse(output):
    """(offenders, errors): offenders as {(file, line): (function, lines)}."""
    offenders, errors, last = {}, [], None
    for line in output.splitlines():
        m = WARNING_RE.match(line)
        if m:
            last = (os.path.realpath(m.group(1)), int(m.group(2)))
            offenders.setdefault(last, [m.group(3), None])
            continue
        m = NOTE_RE.match(line)
        if m and last and (os.path.realpath(m.group(1)), int(m.group(2))) == last:
            offenders[last][1] = int(m.group(3))
            continue
        m = ERROR_RE.match(line)
        if m:
            message = re.sub(r" \[clang-diagnostic-error\]$", "", m.group(3))
            errors.append((os.path.realpath(m.group(1)), int(m.group(2)), message))
    return offenders, errors


def check(tidy, source_dir, build_dir, folders, max_lines, jobs):
    """Returns (offenders, problems, number of files)."""
    source_dir = os.path.realpath(source_dir)
    database = os.path.join(build_dir, "compile_commands.json")
    problems = []
    if not os.path.exists(database):
        return {}, [f"{database} is missing (CMAKE_EXPORT_COMPILE_COMMANDS)"], 0
    with open(database, encoding="utf-8") as f:
        compiled = {os.path.realpath(os.path.join(e["directory"], e["file"])) for e in json.load(f)}
    files = []
    for folder in folders:
        for root, dirs, names in os.walk(os.path.join(source_dir, folder)):
            dirs.sort()
            files += [os.path.join(root, n) for n in sorted(names) if n.endswith((".cpp", ".cc"))]
    if not files:
        problems.append(f"no .cpp files under {', '.join(folders)} in {source_dir}")
    for path in files:
        if os.path.realpath(path) not in compiled:
            problems.append(f"{os.path.relpath(path, source_dir)}: not in {database}, so not checked")
    files = [p for p in files if os.path.realpath(p) in compiled]

    offenders = {}
    with concurrent.futures.ThreadPoolExecutor(max_workers=jobs) as pool:
        futures = {pool.submit(run_one, tidy_command(tidy, build_dir, source_dir, folders,
                                                     max_lines, p)): p for p in files}
        for future in concurrent.futures.as_completed(futures):
            path = futures[future]
            rc, output = future.result()
            found, errors = parse(output)
            for key, value in found.items():
                offenders.setdefault(key, value)
            rel = os.path.relpath(path, source_dir)
            for file, line, message in errors:
                problems.append(f"{rel}: clang rejects it, so it is not reliably measured: "
                                f"{os.path.relpath(file, source_dir)}:{line}: {message}")
            if rc != 0 and not errors:
                tail = output.strip().splitlines()[-3:]
                problems.append(f"{rel}: clang-tidy exited {rc}: {' / '.join(tail)}")
    return offenders, sorted(set(problems)), len(files)


def report(offenders, source_dir, max_lines):
    source_dir = os.path.realpath(source_dir)
    rows = sorted((os.path.relpath(f, source_dir), line, name, n)
                  for (f, line), (name, n) in offenders.items())
    if rows:
        width = max(len(f"{f}:{l}") for f, l, _, _ in rows)
        print(f"functions over {max_lines} lines: {len(rows)}")
        for f, line, name, n in rows:
            print(f"  {f'{f}:{line}':<{width}}  {n if n is not None else '?':>4} lines  {name}")
    return rows


def self_test(args):
    scratch = os.path.abspath(args.self_test)
    if os.path.isdir(scratch):
        shutil.rmtree(scratch)
    os.makedirs(os.path.join(scratch, "src"))
    n = args.max_lines
    # clang-tidy counts (line of '}') - (line of '{'): body lines of n - 1 statements give n.
    def function(name, length):
        body = "".join(f"  x += {i};\n" for i in range(length - 1))
        return f"int {name}(int x) {{\n{body}  return x; }}\n"
    sources = {
        "src/sizes.cpp": function("fitsExactly", n) + function("oneLineTooLong", n + 1),
        "src/broken.cpp": "int broken() { return undeclared; }\n",
        # A long function in a header, seen by two files: reported once, at the header.
        "src/inline.h": "#pragma once\ninline " + function("inlineTooLong", n + 5),
        "src/user1.cpp": '#include "inline.h"\nint one() { return inlineTooLong(1); }\n',
        "src/user2.cpp": '#include "inline.h"\nint two() { return inlineTooLong(2); }\n',
    }
    entries = []
    for rel, text in sources.items():
        path = os.path.join(scratch, rel)
        with open(path, "w", encoding="utf-8") as f:
            f.write(text)
        if rel.endswith(".cpp"):
            entries.append({"directory": scratch, "file": path,
                            "command": f"c++ -std=c++17 -c {path} -o {path}.o"})
    with open(os.path.join(scratch, "compile_commands.json"), "w", encoding="utf-8") as f:
        json.dump(entries, f)
    offenders, problems, _ = check(args.clang_tidy, scratch, scratch, ["src"], n, args.jobs)
    rows = report(offenders, scratch, n)
    failures = []
    expected = [("src/inline.h", "inlineTooLong", n + 5), ("src/sizes.cpp", "oneLineTooLong", n + 1)]
    if [(r[0], r[2], r[3]) for r in rows] != expected:
        failures.append(f"expected exactly {expected} reported, got {rows}")
    if not any(p.startswith("src/broken.cpp: clang rejects it") for p in problems):
        failures.append(f"expected src/broken.cpp reported as rejected, got {problems}")
    for p in problems:
        print("  " + p)
    if failures:
        print("self-test FAILED:\n  " + "\n  ".join(failures))
        return 1
    print(f"self-test passed: a function of {n} lines passes; one of {n + 1} lines, a long one in a "
          "header (once for its two includers) and a broken file are reported")
    return 0


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--source-dir")
    parser.add_argument("--build-dir")
    parser.add_argument("--clang-tidy", default="clang-tidy")
    parser.add_argument("--max-lines", type=int, default=80)
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--self-test", metavar="SCRATCH_DIR")
    parser.add_argument("folders", nargs="*")
    args = parser.parse_args()
    if not shutil.which(args.clang_tidy):
        print(f"clang-tidy not found ({args.clang_tidy}); tools/install-deps.sh installs it")
        return 1
    if args.self_test:
        return self_test(args)
    if not (args.source_dir and args.build_dir and args.folders):
        parser.error("--source-dir, --build-dir and at least one folder are needed")
    start = time.monotonic()
    offenders, problems, count = check(args.clang_tidy, args.source_dir, args.build_dir,
                                       args.folders, args.max_lines, args.jobs)
    rows = report(offenders, args.source_dir, args.max_lines)
    if problems:
        print(f"{len(problems)} files could not be checked cleanly:")
        for p in problems:
            print("  " + p)
    seconds = time.monotonic() - start
    print(f"{count} files of {', '.join(args.folders)} checked in {seconds:.0f} s "
          f"with {args.jobs} jobs: {len(rows)} functions over {args.max_lines} lines")
    return 1 if rows or problems else 0


if __name__ == "__main__":
    sys.exit(main())
