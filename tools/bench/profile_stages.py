#!/usr/bin/env python3
"""Where the render loop's time goes, by stage, from a perf profile.

    perf record -F 999 -o prof.data build/tools/bench_trace --threads 1 --only render
    perf report -i prof.data --no-children -g none --sort dso,symbol > prof.txt
    tools/bench/profile_stages.py prof.txt

Each sampled (dso, symbol) is assigned to a stage by the first pattern below that
it matches (Embree's own code is stripped, so its library counts as a whole);
prints one line per stage with its share of all samples, largest first, and the
symbols left unassigned under "other". The shares are of self time: inlined code
counts where the compiler put it (PixelTracer::traceRow and generateRays are inlined
into the traceBand lambda, which is therefore listed as its own stage)."""
import re
import sys

STAGES = [
    ("Embree traversal and intersection (libembree3)", [r"^libembree"]),
    ("filter callback and hit classification", [r"intersectFilter", r"Classifier::classify", r"hitAlpha",
                                                r"alphaMode", r"recordEveryHit"]),
    ("query set-up and hit lists (fillRay, checkRay, finishHits, sort)", [r"allHitsBatch", r"finishHits", r"checkRay",
                                                                          r"fillRay", r"Accel::allHits", r"hitLess",
                                                                          r"AccelHit", r"mayBeBackFace",
                                                                          r"cullChunk", r"cullFilter", r"Accel::blocked"]),
    ("ray generation (sampler, camera)", [r"CameraModel::generate", r"CameraModel::pinhole", r"PixelSampler",
                                          r"sampleHash", r"permutation",
                                          r"squareToDisk", r"__nextafterf", r"__fminf", r"toAccelRay", r"rayFloat",
                                          r"pinholeCells"]),
    ("render loop glue (traceBand: PixelTracer::traceRow, generateRays inlined)", [r"traceBand", r"PixelTracer"]),
    ("shading (surface, material, lights, shadow set-up)", [r"TraceScene::surface", r"TraceScene::faceSurface", r"TraceScene::faceNormal", r"TraceScene::newFaceNormal", r"TraceScene::faceLane",
                                                            r"shadingNormals", r"fillMaterial", r"interpolate",
                                                            r"baseColor", r"Shader::", r"shadeFromVertices",
                                                            r"sampleTexture", r"idColor"]),
    ("fragments (per-ray fragment lists, volumes)", [r"fragmentsFromHits", r"intersectVolume", r"emitVolume",
                                                      r"collectVolumes", r"RayFragmentTracer"]),
    ("film (per-ray composite, beauty)", [r"PixelFilm::endRay", r"compositeRay", r"CoincidentVolumes",
                                          r"PixelFilm::begin", r"renderer::.*composite"]),
    ("error-bound verification (flattening the clustered pixel)", [r"flattenPixel", r"flattenSubpixel",
                                                                    r"flattenSubset", r"formAdditiveGroups",
                                                                    r"preparePixel", r"flatten", r"measure",
                                                                    r"__expm1", r"__log1p", r"__ieee754_log",
                                                                    r"__ieee754_exp", r"rankCells", r"splitPixel",
                                                                    r"clusterPixelBounded"]),
    ("clustering (clusterPixel and helpers)", [r"clusterPixel", r"singleSurfacePixel", r"cluster_paths::", r"radixSort",
                                               r"fragmentLess", r"angleDegrees", r"acos",
                                               r"cellGroups", r"CellRays", r"checkFragments", r"emitGroup",
                                               r"emitSamples", r"buildClusters", r"visibleOrder", r"VisibleOrder", r"generalPath",
                                               r"sortKeys", r"fitDistance",
                                               r"sortByDepth", r"unclusteredPixel", r"__introsort_loop",
                                               r"__insertion_sort", r"__llround", r"coverageCount", r"capSamples",
                                               r"PixelFilm::finish", r"mergeCost", r"cosineOf"]),
    ("deep file writing (zlib, OpenEXR, deep band)", [r"^libz", r"^libOpenEXR", r"^libIex", r"^libImath",
                                                      r"makeDeepBand", r"writeChunk", r"BandFinisher", r"DeepImage"]),
    ("memory (malloc, free, memcpy, memmove)", [r"malloc", r"free", r"memmove", r"memcpy", r"memset", r"_int_",
                                                r"operator new", r"operator delete", r"cfree"]),
    ("process start (dynamic loader: relocations)", [r"^ld-linux"]),
    ("threads and kernel (TBB, scheduler, page faults)", [r"^libtbb", r"^\[kernel", r"tbb::"]),
]


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    line_re = re.compile(r"^\s*([0-9.]+)%\s+(\S+)\s+\[[.k]\]\s+(.*?)\s*$")
    totals = {name: 0.0 for name, _ in STAGES}
    other = {}
    for line in open(sys.argv[1], encoding="utf-8", errors="replace"):
        m = line_re.match(line)
        if not m:
            continue
        share, dso, symbol = float(m.group(1)), m.group(2), m.group(3)
        for name, patterns in STAGES:
            if any(re.search(p, dso if p.startswith("^") else symbol) for p in patterns):
                totals[name] += share
                break
        else:
            key = f"{dso} {symbol[:80]}"
            other[key] = other.get(key, 0.0) + share
    rows = sorted(totals.items(), key=lambda kv: -kv[1])
    rows.append(("other", sum(other.values())))
    for name, share in rows:
        print(f"{share:6.1f}%  {name}")
    for key, share in sorted(other.items(), key=lambda kv: -kv[1])[:8]:
        print(f"        other: {share:5.2f}%  {key}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
