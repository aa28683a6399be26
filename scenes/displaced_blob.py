#!/usr/bin/env python3
"""Writes scenes/displaced_blob.gltf and displaced_blob.json: the micropolygon
scene of renderer/tessellate (docs/micropolygons.md). An icosahedron cage,
Loop-subdivided at a shading rate of one pixel and displaced along its normal
by procedural noise, crosses the frame during the shutter in front of a grey
wall: dense, motion-blurred micropolygons, the case that makes naive deep output
explode and that clustering must collapse.

Run from anywhere: python3 scenes/displaced_blob.py. Uses the glTF writer of
scenes/make_scenes.py. Pure standard library.
"""
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from make_scenes import Gltf, rect, settings  # noqa: E402


def icosahedron(radius):
    """The 12 vertices and 20 outward (counter-clockwise) triangles of an icosahedron."""
    t = (1.0 + math.sqrt(5.0)) / 2.0
    raw = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t),
           (0, -1, -t), (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    norm = [tuple(c / math.sqrt(sum(x * x for x in v)) for c in v) for v in raw]
    tris = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
            (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
            (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    return [tuple(radius * c for c in n) for n in norm], norm, tris


def main():
    g = Gltf()
    blob = g.mesh("blob", *icosahedron(1.2), g.material("clay", (0.9, 0.45, 0.2, 1)))
    node = g.node("blob", blob, translation=(-0.5, 0, 0))
    g.animate_translation(node, [0.0, 1.0], [(-0.5, 0, 0), (0.5, 0, 0)])
    g.node("wall", g.mesh("wall", *rect(-4, 4, -3, 3), g.material("wall", (0.5, 0.5, 0.5, 1))),
           translation=(0, 0, -1.6))
    g.directional_light("sun", (-0.5, -0.6, -0.8))
    g.save("displaced_blob")
    settings("displaced_blob", {
        "resolution": [160, 120],
        "shutter": {"open": 0.0, "close": 0.5},
        "camera": {"position": [0, 0.4, 4.6], "target": [0, 0, 0], "yfovDegrees": 40},
        "subdivision": {"blob": {"scheme": "loop", "shadingRate": 1.0,
                                 "displacement": {"amplitude": 0.12, "frequency": 2.5}}}})


if __name__ == "__main__":
    main()
