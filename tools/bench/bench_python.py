#!/usr/bin/python3
"""bench_python: reading a deep file and flattening it from Python (deepref.read +
deepref.flatten) against the same two steps in C++ (bench_python_read_flatten:
deep::exr::readDeep + deep::flattenImage), alternating runs in one invocation,
writing no file while timing. Prints each run, the medians and the ratio
Python / C++ of read + flatten. No assertion: a benchmark, not a test.

  PYTHONPATH=build/python /usr/bin/python3 tools/bench/bench_python.py [FILE.exr] [--repeat N]

Without FILE it uses build/bench/demo_1920x1080.deep.exr, rendering it first with
`deepref render scenes/demo.json --resolution 1920x1080` when it is missing.
"""
import argparse
import os
import pathlib
import statistics
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[2]


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("file", nargs="?", help="deep EXR to read and flatten")
    p.add_argument("--repeat", type=int, default=5, help="runs of each (default 5)")
    p.add_argument("--build", default=str(ROOT / "build"), help="build folder (default build/)")
    args = p.parse_args()
    build = pathlib.Path(args.build)
    sys.path.insert(0, str(build / "python"))
    import deepref

    path = pathlib.Path(args.file) if args.file else build / "bench" / "demo_1920x1080.deep.exr"
    if not path.exists():
        if args.file:
            sys.exit("bench_python: %s: no such file" % path)
        path.parent.mkdir(parents=True, exist_ok=True)
        print("rendering %s (once)" % path, flush=True)
        subprocess.run([str(build / "tools" / "deepref"), "render", str(ROOT / "scenes" / "demo.json"), "-o",
                        str(path), "--resolution", "1920x1080", "--quiet"], check=True)
    cpp = build / "tools" / "bench_python_read_flatten"

    def run_cpp():
        out = subprocess.run([str(cpp), str(path)], check=True, capture_output=True, text=True).stdout.split()
        return float(out[1]), float(out[3]), int(out[5])

    def run_python():
        t0 = time.perf_counter()
        image = deepref.read(str(path))
        t1 = time.perf_counter()
        flat = deepref.flatten(image)
        t2 = time.perf_counter()
        assert flat.shape == (image.height, image.width, 4)
        return t1 - t0, t2 - t1, image.total_samples

    run_cpp()  # warm the page cache and both code paths once, untimed
    run_python()
    cpp_runs, py_runs = [], []
    for i in range(args.repeat):
        c, py = run_cpp(), run_python()
        assert c[2] == py[2], "the two sides read different sample counts"
        cpp_runs.append(c)
        py_runs.append(py)
        print("run %d: C++ read %.3f s flatten %.3f s | Python read %.3f s flatten %.3f s" % (i + 1, c[0], c[1], py[0], py[1]),
              flush=True)
    med = lambda runs, k: statistics.median(r[k] for r in runs)  # noqa: E731
    cpp_total = statistics.median(r[0] + r[1] for r in cpp_runs)
    py_total = statistics.median(r[0] + r[1] for r in py_runs)
    print("%s: %d samples, %d threads available" % (path, cpp_runs[0][2], os.cpu_count()))
    print("median C++    read %.3f s  flatten %.3f s  total %.3f s" % (med(cpp_runs, 0), med(cpp_runs, 1), cpp_total))
    print("median Python read %.3f s  flatten %.3f s  total %.3f s" % (med(py_runs, 0), med(py_runs, 1), py_total))
    print("ratio Python / C++ (read + flatten): %.3f" % (py_total / cpp_total))


if __name__ == "__main__":
    main()
