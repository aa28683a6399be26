#!/usr/bin/env python3
"""Writes deepref's particle and hair scenes (issue 14): scenes/particles.gltf and
scenes/hair.gltf with their settings files, and the proof settings
scenes/proofs/{particles,hair}{,_a,_b}.json that `deepref prove` renders.

Each glTF holds three glTF scenes over the same nodes: "AB" (everything), "A"
(the particles or the hair alone) and "B" (the surface behind or under them), so
that the element and its background can be rendered apart, merged as deep files
and compared with the joint render.

- particles: a burst of 3000 spheres (glTF POINTS, per-point COLOR_0 and
  _RADIUS, a semi-transparent BLEND material) expanding over the shutter (node
  scale animation: transform motion blur) in front of a wall.
- hair: a patch of 1024 strands of 6 vertices (glTF LINES, chained into strands
  by the loader; width and taper from the mesh's extras, COLOR_0 from root to
  tip) swaying over the shutter (node translation) over a ground plane.

Deterministic (its own linear congruential generator, no `random`): running it
again writes the same bytes. Run from anywhere: python3 scenes/make_prims.py
"""
import json
import math
import os
import sys

sys.dont_write_bytecode = True  # importing make_scenes leaves no __pycache__ in scenes/
from make_scenes import Gltf, quat_axis_angle, rect  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
PROOFS = os.path.join(HERE, "proofs")


class Lcg:
    """Numerical Recipes' 32-bit LCG: the same numbers on every Python."""

    def __init__(self, seed):
        self.state = seed & 0xFFFFFFFF

    def uniform(self):
        self.state = (1664525 * self.state + 1013904223) & 0xFFFFFFFF
        return self.state / 4294967296.0


def primitive(g, mode, attributes, material, indices=None):
    """A primitive of `mode` whose attributes are {name: (values, type)}."""
    prim = {"attributes": {}, "mode": mode, "material": material}
    for name, (values, kind) in attributes.items():
        prim["attributes"][name] = g._accessor(values, kind, target=34962, minmax=(name == "POSITION"))
    if indices is not None:
        prim["indices"] = g._accessor(indices, "SCALAR", floats=False, target=34963)
    return prim


def animate(g, node, path, times, values):
    t = g._accessor(times, "SCALAR")
    g.doc["accessors"][t]["min"], g.doc["accessors"][t]["max"] = [min(times)], [max(times)]
    v = g._accessor(values, "VEC3")
    g.doc.setdefault("animations", []).append({
        "name": path, "samplers": [{"input": t, "output": v, "interpolation": "LINEAR"}],
        "channels": [{"sampler": 0, "target": {"node": node, "path": path}}]})


def three_scenes(g, part_a, part_b, shared):
    g.doc["scenes"] = [{"name": "AB", "nodes": part_a + part_b + shared},
                       {"name": "A", "nodes": part_a + shared}, {"name": "B", "nodes": part_b + shared}]


def write_json(path, body):
    with open(path, "w") as f:
        json.dump(body, f, indent=1)
        f.write("\n")


def write_settings(name, camera, shutter, extra=None):
    """The shipped settings (lambert, the joint scene) and the three proof settings (unlit)."""
    shipped = {"scene": name + ".gltf", "gltfScene": "AB", "resolution": [160, 120], "camera": camera,
               "shutter": shutter}
    shipped.update(extra or {})
    write_json(os.path.join(HERE, name + ".json"), shipped)
    for suffix, part in (("", "AB"), ("_a", "A"), ("_b", "B")):
        proof = {"scene": "../" + name + ".gltf", "gltfScene": part, "resolution": [96, 72], "camera": camera,
                 "shutter": shutter, "shading": "unlit"}
        proof.update(extra or {})
        write_json(os.path.join(PROOFS, name + suffix + ".json"), proof)


def particles():
    g = Gltf()
    rng = Lcg(14)
    positions, colors, radii = [], [], []
    for _ in range(3000):
        z = 2.0 * rng.uniform() - 1.0
        phi = 2.0 * math.pi * rng.uniform()
        s = math.sqrt(max(0.0, 1.0 - z * z))
        distance = 0.25 + 0.65 * rng.uniform() ** 0.7
        positions.append((distance * s * math.cos(phi), distance * s * math.sin(phi) * 0.8, distance * z * 0.6))
        heat = 1.0 - (distance - 0.25) / 0.65
        colors.append((1.0, 0.35 + 0.6 * heat, 0.05 + 0.5 * heat * heat))
        radii.append(0.006 + 0.014 * rng.uniform())
    spark = g.material("spark", (1, 1, 1, 0.75), alpha_mode="BLEND")
    prim = primitive(g, 0, {"POSITION": (positions, "VEC3"), "COLOR_0": (colors, "VEC3"),
                            "_RADIUS": (radii, "SCALAR")}, spark)
    g.doc["meshes"].append({"name": "burst", "primitives": [prim], "extras": {"radius": 0.01}})
    burst = g.node("burst", len(g.doc["meshes"]) - 1, translation=(0, 0.1, 0.5), root=False)
    animate(g, burst, "scale", [0.0, 1.0], [(0.8, 0.8, 0.8), (1.2, 1.2, 1.2)])
    wall = g.node("wall", g.mesh("wall", *rect(-2.2, 2.2, -1.6, 1.6), g.material("wall", (0.35, 0.45, 0.6, 1))),
                  translation=(0, 0, -0.6), root=False)
    sun = g.directional_light("sun", (-0.3, -0.5, -1.0))
    three_scenes(g, [burst], [wall], [sun])
    g.save("particles")
    camera = {"position": [0, 0.2, 3.2], "target": [0, 0.05, 0], "yfovDegrees": 40}
    write_settings("particles", camera, {"open": 0.3, "close": 0.7})


def strand(rng, x, z):
    """Six vertices from the root (x, 0, z) up, leaning and bending under gravity."""
    height = 0.3 + 0.15 * rng.uniform()
    angle = 2.0 * math.pi * rng.uniform()
    lean = 0.1 + 0.25 * rng.uniform()
    points = []
    for k in range(6):
        f = k / 5.0
        out = lean * height * f * f * 1.6
        points.append((x + out * math.cos(angle), height * f - 0.15 * lean * f ** 3, z + out * math.sin(angle)))
    return points


def hair():
    g = Gltf()
    rng = Lcg(15)
    positions, colors, pairs = [], [], []
    for i in range(32):
        for j in range(32):
            x = -0.8 + 1.6 * (i + rng.uniform()) / 32.0
            z = -0.8 + 1.6 * (j + rng.uniform()) / 32.0
            base = len(positions)
            for k, p in enumerate(strand(rng, x, z)):
                positions.append(p)
                colors.append((0.25 + 0.12 * k, 0.14 + 0.1 * k, 0.05 + 0.03 * k))
            pairs += [index for k in range(5) for index in (base + k, base + k + 1)]
    fur = g.material("fur", (1, 1, 1, 1))
    prim = primitive(g, 1, {"POSITION": (positions, "VEC3"), "COLOR_0": (colors, "VEC3")}, fur, pairs)
    g.doc["meshes"].append({"name": "fur", "primitives": [prim], "extras": {"width": 0.012, "taper": 0.15}})
    fur_node = g.node("fur", len(g.doc["meshes"]) - 1, root=False)
    animate(g, fur_node, "translation", [0.0, 1.0], [(-0.03, 0, 0), (0.03, 0, 0)])
    ground = g.node("ground", g.mesh("ground", *rect(-1.1, 1.1, -1.1, 1.1), g.material("ground", (0.5, 0.42, 0.3, 1))),
                    rotation=quat_axis_angle((1, 0, 0), -90), root=False)
    sun = g.directional_light("sun", (-0.4, -0.8, -0.5))
    three_scenes(g, [fur_node], [ground], [sun])
    g.save("hair")
    camera = {"position": [0, 1.0, 2.3], "target": [0, 0.12, 0], "yfovDegrees": 40}
    write_settings("hair", camera, {"open": 0.25, "close": 0.75})


if __name__ == "__main__":
    particles()
    hair()
