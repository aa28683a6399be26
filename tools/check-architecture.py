#!/usr/bin/env python3
"""Checks docs/architecture.md against the build and the sources.

The document holds three checked tables, each after a marker line
`<!-- checked: NAME -->`:

  targets   | target | kind | folder | links |
            every target CMake defines outside tests/, from the dump that
            tests/architecture.cmake writes (build/architecture/targets.tsv).
  headers   | folder | public headers | internal headers |
            every folder of common/, deep/, renderer/, tools/ that holds
            headers, with exactly the headers on disk; an internal header may
            be included only from its own folder (tests included).
  includes  | includes | only from |
            an #include whose target starts with one of the prefixes
            (`<OpenEXR/`, `"renderer/`) may appear only in files under one of
            the listed folders (`deep/exr/`), matching a listed glob
            (`deep/exr/*.cpp`) or listed by name; tests/ is exempt.

Beyond the tables: a file may include a project header only from its own
folder or from a folder whose target its own target links (directly or
through others), the project's target graph has no cycle, and every header
the document names in backticks exists.

Exit status 0 when the document matches, 1 with one line per difference.
`--print-targets` prints the build's targets table, ready to paste.
`--self-test DIR` instead breaks the document, the target dump and the sources
(in memory, and one doc copy in DIR run as a separate process) and exits 0
only if every break is reported.
"""

import argparse
import fnmatch
import os
import re
import subprocess
import sys

SCOPE = ("common", "deep", "renderer", "tools")  # folders whose sources are checked
SOURCE_EXTENSIONS = (".h", ".hpp", ".cpp", ".cc")
KINDS = {
    "STATIC_LIBRARY": "static",
    "SHARED_LIBRARY": "shared",
    "MODULE_LIBRARY": "module",
    "OBJECT_LIBRARY": "object",
    "INTERFACE_LIBRARY": "interface",
    "EXECUTABLE": "executable",
    "UTILITY": "utility",
}
INCLUDE_RE = re.compile(r'^\s*#\s*include\s*([<"])([^>"]+)[>"]')


# ---------------------------------------------------------------- inputs

class Target:
    def __init__(self, name, kind, sources, links):
        self.name = name
        self.kind = kind
        self.sources = sources
        self.links = links

    @property
    def folder(self):
        """The deepest folder holding all of the target's sources, '-' for none."""
        if not self.sources:
            return "-"
        common = os.path.commonpath([os.path.dirname(s) or "." for s in self.sources])
        return "-" if common in ("", ".") else common + "/"


def normalize_link(item):
    item = item.strip()
    m = re.fullmatch(r"\$<LINK_ONLY:(.*)>", item)
    if m:
        item = m.group(1)
    if not item or item.startswith("::@"):
        return None  # CMake's directory markers for links made from another directory
    if os.path.isabs(item):
        return os.path.basename(item)  # a find_library() result such as libosdCPU.so
    return item


def read_targets(path):
    targets = {}
    with open(path, encoding="utf-8") as f:
        for line in f:
            line = line.rstrip("\n")
            if not line or line.startswith("#"):
                continue
            fields = line.split("\t")
            if len(fields) != 4:
                raise SystemExit(f"{path}: malformed line: {line!r}")
            name, kind, sources, links = fields
            sources = [s for s in sources.split(";") if s]
            normalized = []
            for item in links.split(";"):
                item = normalize_link(item)
                if item and item not in normalized:
                    normalized.append(item)
            targets[name] = Target(name, KINDS.get(kind, kind.lower()), sources, normalized)
    return targets


def read_sources(source_dir):
    """Every source file under SCOPE and tests/, as {relative path: text}."""
    files = {}
    for top in SCOPE + ("tests",):
        for root, dirs, names in os.walk(os.path.join(source_dir, top)):
            dirs[:] = sorted(d for d in dirs if d != "data")
            for name in sorted(names):
                if name.endswith(SOURCE_EXTENSIONS):
                    full = os.path.join(root, name)
                    rel = os.path.relpath(full, source_dir).replace(os.sep, "/")
                    with open(full, encoding="utf-8", errors="replace") as f:
                        files[rel] = f.read()
    return files


def cells(row):
    row = row.strip()
    if row.startswith("|"):
        row = row[1:]
    if row.endswith("|"):
        row = row[:-1]
    return [c.strip() for c in row.split("|")]


def words(cell):
    """A table cell as a list of names: backticks, commas and 'none'/'-' removed."""
    out = []
    for w in re.split(r"[\s,]+", cell.replace("`", " ")):
        if w and w not in ("-", "none", "(none)"):
            out.append(w)
    return out


def checked_table(doc, name, problems):
    """The rows (lists of cells) of the table after `<!-- checked: name -->`."""
    lines = doc.splitlines()
    marker = f"<!-- checked: {name} -->"
    starts = [i for i, l in enumerate(lines) if l.strip() == marker]
    if len(starts) != 1:
        problems.append(f"docs/architecture.md: expected one '{marker}' line, found {len(starts)}")
        return None
    i = starts[0] + 1
    while i < len(lines) and not lines[i].strip():
        i += 1
    table = []
    while i < len(lines) and lines[i].strip().startswith("|"):
        table.append(lines[i])
        i += 1
    if len(table) < 2:
        problems.append(f"docs/architecture.md: no markdown table after '{marker}'")
        return None
    return [cells(r) for r in table[2:]]


# ---------------------------------------------------------------- checks

def check_targets(doc, targets, problems):
    rows = checked_table(doc, "targets", problems)
    if rows is None:
        return
    documented = {}
    for r in rows:
        if len(r) != 4:
            problems.append(f"targets table: row {'|'.join(r)!r} should have 4 cells "
                            "(target | kind | folder | links)")
            continue
        name = r[0].strip("` ")
        if name in documented:
            problems.append(f"targets table: {name} is listed twice")
        documented[name] = (r[1].strip("` "), r[2].strip("` "), words(r[3]))
    for name, t in sorted(targets.items()):
        if name not in documented:
            links = ", ".join(t.links) or "nothing"
            problems.append(f"target {name} ({t.kind}, {t.folder}, links {links}) is built "
                            "but missing from the targets table")
    for name, (kind, folder, links) in sorted(documented.items()):
        t = targets.get(name)
        if t is None:
            problems.append(f"targets table lists {name}, which the build does not define")
            continue
        if kind != t.kind:
            problems.append(f"{name}: the build makes it {t.kind}, the table says {kind}")
        if folder.rstrip("/") != t.folder.rstrip("/"):
            problems.append(f"{name}: its sources are in {t.folder}, the table says {folder}")
        for link in t.links:
            if link not in links:
                problems.append(f"{name} links {link} in the build; the table does not list it")
        for link in links:
            if link not in t.links:
                problems.append(f"{name}: the table says it links {link}; the build does not")


def link_closure(targets):
    closure = {}
    for name in targets:
        seen, stack = set(), [name]
        while stack:
            n = stack.pop()
            if n in seen or n not in targets:
                continue
            seen.add(n)
            stack.extend(targets[n].links)
        closure[name] = seen
    return closure


def check_cycles(targets, problems):
    state = {}

    def visit(n, path):
        state[n] = "open"
        for m in targets[n].links:
            if m not in targets:
                continue
            if state.get(m) == "open":
                cycle = path[path.index(m):] + [m]
                problems.append("target graph has a cycle: " + " -> ".join(cycle))
            elif m not in state:
                visit(m, path + [m])
        state[n] = "done"

    for n in sorted(targets):
        if n not in state:
            visit(n, [n])


def folder_of(path):
    return os.path.dirname(path) + "/"


def check_headers(doc, files, problems):
    rows = checked_table(doc, "headers", problems)
    if rows is None:
        return {}
    on_disk = {}
    for path in files:
        if path.split("/")[0] in SCOPE and path.endswith((".h", ".hpp")):
            on_disk.setdefault(folder_of(path), set()).add(os.path.basename(path))
    documented, internal = {}, {}
    for r in rows:
        if len(r) != 3:
            problems.append(f"headers table: row {'|'.join(r)!r} should have 3 cells "
                            "(folder | public headers | internal headers)")
            continue
        folder = r[0].strip("` ").rstrip("/") + "/"
        public, private = words(r[1]), words(r[2])
        documented[folder] = set(public) | set(private)
        for h in private:
            internal[folder + h] = folder
        for h in public + private:
            if h not in on_disk.get(folder, set()):
                problems.append(f"headers table lists {folder}{h}, which does not exist")
    for folder, names in sorted(on_disk.items()):
        for h in sorted(names - documented.get(folder, set())):
            problems.append(f"{folder}{h} exists but the headers table does not list it")
    for path, text in sorted(files.items()):
        for lineno, (kind, inc) in includes_of(text):
            if kind == '"' and inc in internal and folder_of(path) != internal[inc]:
                problems.append(f"{path}:{lineno} includes {inc}, internal to {internal[inc]}")
    return internal


def check_named_headers(doc, files, problems):
    """Every header the document names in backticks exists (catches a stale `pixel.h`)."""
    basenames = {os.path.basename(p) for p in files}
    for token in sorted(set(re.findall(r"`([^`\s]+\.h)`", doc))):
        if token.startswith("<") or "*" in token:
            continue
        if "/" in token:
            if token not in files:
                problems.append(f"docs/architecture.md names {token}, which does not exist")
        elif token not in basenames:
            problems.append(f"docs/architecture.md names {token}, which no folder holds")


def includes_of(text):
    for lineno, line in enumerate(text.splitlines(), 1):
        m = INCLUDE_RE.match(line)
        if m:
            yield lineno, (m.group(1), m.group(2))


def allows(entry, path):
    """An 'only from' entry: a folder (`deep/exr/`), a glob (`deep/exr/*.cpp`) or a file."""
    if entry.endswith("/"):
        return path.startswith(entry)
    if "*" in entry:
        return fnmatch.fnmatchcase(path, entry)
    return path == entry


def check_include_rules(doc, files, problems):
    rows = checked_table(doc, "includes", problems)
    if rows is None:
        return
    rules = []
    for r in rows:
        if len(r) != 2:
            problems.append(f"includes table: row {'|'.join(r)!r} should have 2 cells "
                            "(includes | only from)")
            continue
        patterns = r[0].replace("`", " ").split()
        allowed = words(r[1])
        for p in patterns:
            if p[0] not in '<"':
                problems.append(f"includes table: pattern {p!r} must start with < or \"")
        rules.append((patterns, allowed))
    for path, text in sorted(files.items()):
        if path.split("/")[0] not in SCOPE:
            continue  # tests/ may build broken files with the libraries themselves
        for lineno, (kind, inc) in includes_of(text):
            spelled = kind + inc
            for patterns, allowed in rules:
                if not any(spelled.startswith(p) for p in patterns):
                    continue
                if not any(allows(a, path) for a in allowed):
                    problems.append(f"{path}:{lineno} includes {spelled}{'>' if kind == '<' else kind}"
                                    f", allowed only in {' '.join(allowed)}")


def check_include_graph(targets, files, problems):
    """Project includes follow the link graph: a file may include a header of its own
    folder or of a folder whose target its own target links, directly or not."""
    closure = link_closure(targets)
    by_source, by_folder = {}, {}
    for t in targets.values():
        for s in t.sources:
            by_source.setdefault(s, set()).add(t.name)
            by_folder.setdefault(folder_of(s), set()).add(t.name)
    for path, text in sorted(files.items()):
        if path.split("/")[0] not in SCOPE:
            continue
        folder = folder_of(path)
        if path.endswith((".cpp", ".cc")):
            own = by_source.get(path, set())
            if not own:
                problems.append(f"{path} is compiled by no target")
                continue
        else:
            own = by_folder.get(folder, set())
        reach = set().union(*(closure[t] for t in own)) if own else set()
        for lineno, (kind, inc) in includes_of(text):
            if kind != '"' or inc.split("/")[0] not in SCOPE or folder_of(inc) == folder:
                continue
            theirs = by_folder.get(folder_of(inc), set())
            if not theirs:
                problems.append(f"{path}:{lineno} includes {inc}, whose folder no target builds")
            elif not own:
                problems.append(f"{path}:{lineno} includes {inc}, but {folder} has no target")
            elif not theirs & reach:
                problems.append(f"{path}:{lineno} includes {inc} ({', '.join(sorted(theirs))}), "
                                f"which {', '.join(sorted(own))} does not link")


def check(doc, targets, files):
    problems = []
    check_targets(doc, targets, problems)
    check_cycles(targets, problems)
    check_headers(doc, files, problems)
    check_named_headers(doc, files, problems)
    check_include_rules(doc, files, problems)
    check_include_graph(targets, files, problems)
    return problems


# ---------------------------------------------------------------- self-test

def self_test(args, doc, targets, files):
    import copy
    baseline = set(check(doc, targets, files))
    failures = []

    def expect(what, doc2, targets2, files2, needle):
        new = [p for p in check(doc2, targets2, files2) if p not in baseline]
        hits = [p for p in new if needle in p]
        print(f"self-test: {what}: " + (hits[0] if hits else "NOT REPORTED"))
        if not hits:
            failures.append(f"{what}: expected a problem containing {needle!r}; new problems: {new}")

    # 1. The doc loses one edge of the graph: the first project link of the first row that has one.
    rows = doc.splitlines()
    start = rows.index("<!-- checked: targets -->")
    edge = None
    for i in range(start + 1, len(rows)):
        if rows[i].startswith("|") and i > start + 3:
            c = cells(rows[i])
            project_links = [w for w in words(c[3]) if w in targets]
            if project_links:
                edge = (i, c[0].strip("` "), project_links[0])
                break
    if edge is None:
        failures.append("no targets row with a project link to remove")
    else:
        i, name, link = edge
        broken_rows = list(rows)
        broken_rows[i] = re.sub(r"`?\b%s\b`?,?\s*" % re.escape(link), "", rows[i], count=1)
        broken = "\n".join(broken_rows)
        expect(f"edge {name} -> {link} removed from the doc", broken, targets, files,
               f"{name} links {link} in the build")

        # The same broken doc through the command line, as a separate process.
        os.makedirs(args.self_test, exist_ok=True)
        doc_copy = os.path.join(args.self_test, "architecture.md")
        with open(doc_copy, "w", encoding="utf-8") as f:
            f.write(broken)
        run = subprocess.run([sys.executable, os.path.abspath(__file__), "--source-dir",
                              args.source_dir, "--doc", doc_copy, "--targets", args.targets],
                             capture_output=True, text=True)
        ok = run.returncode == 1 and f"{name} links {link} in the build" in run.stdout
        print(f"self-test: checker run on {doc_copy}: exit {run.returncode}"
              + ("" if ok else " (expected 1 and the missing edge named)"))
        if not ok:
            failures.append(f"command line on a broken doc: exit {run.returncode}\n{run.stdout}{run.stderr}")

    # 2. The build gains an edge the doc does not have (deep reaching up into the renderer).
    t2 = copy.deepcopy(targets)
    t2["deepref_deep"].links.append("deepref_renderer")
    expect("edge deepref_deep -> deepref_renderer added to the build", doc, t2, files,
           "deepref_deep links deepref_renderer in the build")
    expect("that edge closes a cycle", doc, t2, files, "target graph has a cycle")

    # 3. A target the table lacks, and a row the build lacks.
    t3 = copy.deepcopy(targets)
    t3["deepref_ghost"] = Target("deepref_ghost", "static", ["deep/ghost.cpp"], ["deepref_deep"])
    expect("a target missing from the table", doc, t3, files,
           "target deepref_ghost (static, deep/, links deepref_deep) is built")
    doc3 = doc.replace("<!-- checked: targets -->\n", "<!-- checked: targets -->\n", 1)
    doc3 = re.sub(r"(<!-- checked: targets -->\n\s*\|[^\n]*\n\|[^\n]*\n)",
                  r"\1| `deepref_phantom` | static | `phantom/` | - |\n", doc3, count=1)
    expect("a table row the build lacks", doc3, targets, files,
           "targets table lists deepref_phantom, which the build does not define")

    # 4. Headers: a stale name in the table and in the prose, a header the table lacks,
    #    an internal header included from outside.
    doc4 = re.sub(r"(<!-- checked: headers -->\n\s*\|[^\n]*\n\|[^\n]*\n)",
                  r"\1| `deep/` | `pixel.h` | - |\n", doc, count=1)
    expect("a header that does not exist in the headers table", doc4, targets, files,
           "headers table lists deep/pixel.h, which does not exist")
    expect("a header that does not exist in the prose", doc + "\n`pixel.h`\n", targets, files,
           "names pixel.h, which no folder holds")
    f4 = dict(files)
    f4["deep/unlisted.h"] = "#pragma once\n"
    expect("a header the table lacks", doc, targets, f4,
           "deep/unlisted.h exists but the headers table does not list it")
    internal = check_headers(doc, files, [])
    if internal:
        inc = sorted(internal)[0]
        f4 = dict(files)
        f4["tests/peek_test.cpp"] = f'#include "{inc}"\n'
        expect("an internal header included from outside", doc, targets, f4,
               f"tests/peek_test.cpp:1 includes {inc}, internal to")
    else:
        failures.append("the headers table lists no internal header to test with")

    # 5. Include rules: one file per broken rule, each added to its folder's target.
    t5 = copy.deepcopy(targets)
    bad = {
        "deep/bad_up.cpp": ['"renderer/render.h"', '"tools/common/png.h"', '"deep/exr/deep_exr.h"'],
        "common/bad_common.cpp": ['"deep/image.h"'],
        "renderer/bad_third_party.cpp": ["<OpenEXR/ImfHeader.h>", "<Imath/half.h>", "<embree3/rtcore.h>",
                                         "<tiny_gltf.h>", "<opensubdiv/far/topologyRefiner.h>"],
        "tools/deepref/bad_tool.cpp": ["<embree3/rtcore.h>"],
        "deep/exr/bad_public.h": ["<OpenEXR/ImfHeader.h>"],
    }
    owners = {"deep/exr/": "deepref_exr", "deep/": "deepref_deep", "common/": "deepref_common",
              "renderer/": "deepref_renderer", "tools/deepref/": "deepref"}
    f5 = dict(files)
    for path, incs in bad.items():
        f5[path] = "".join(f"#include {i}\n" for i in incs)
        owner = owners[folder_of(path)]
        if owner in t5:
            t5[owner].sources.append(path)
    for path, incs in bad.items():
        for n, inc in enumerate(incs, 1):
            expect(f"{path} includes {inc}", doc, t5, f5, f"{path}:{n} includes {inc}")
    expect("deep/ including deep/exr/ (not linked)", doc, t5, f5,
           "deep/bad_up.cpp:3 includes deep/exr/deep_exr.h (deepref_exr), which deepref_deep does not link")
    f5["renderer/orphan.cpp"] = "\n"
    expect("a .cpp that no target compiles", doc, targets, f5, "renderer/orphan.cpp is compiled by no target")

    if failures:
        print("\nself-test FAILED: the checker missed these breaks:")
        for f in failures:
            print("  " + f)
        return 1
    print("self-test passed: every break was reported")
    return 0


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--source-dir", required=True)
    parser.add_argument("--doc", required=True)
    parser.add_argument("--targets", required=True, help="build/architecture/targets.tsv")
    parser.add_argument("--self-test", metavar="SCRATCH_DIR")
    parser.add_argument("--print-targets", action="store_true",
                        help="print the build's targets table (markdown) to paste into the doc")
    args = parser.parse_args()
    if not os.path.exists(args.targets):
        print(f"{args.targets} is missing: re-run CMake (tests/architecture.cmake writes it)")
        return 1
    with open(args.doc, encoding="utf-8") as f:
        doc = f.read()
    targets = read_targets(args.targets)
    if args.print_targets:
        print("| target | kind | folder | links |\n|---|---|---|---|")
        for t in targets.values():
            folder = "-" if t.folder == "-" else f"`{t.folder}`"
            links = ", ".join(f"`{l}`" for l in t.links) or "-"
            print(f"| `{t.name}` | {t.kind} | {folder} | {links} |")
        return 0
    files = read_sources(args.source_dir)
    if args.self_test:
        return self_test(args, doc, targets, files)
    problems = check(doc, targets, files)
    if problems:
        print(f"{args.doc} does not match the build ({len(problems)} differences):")
        for p in problems:
            print("  " + p)
        print("Update docs/architecture.md (or the code) so that they agree.")
        return 1
    print(f"{args.doc} matches the build: {len(targets)} targets, their links, "
          "headers and include rules")
    return 0


if __name__ == "__main__":
    sys.exit(main())
