#!/usr/bin/env python3
"""Writes the bundled test scenes of deepref: small glTF 2.0 files (buffers
embedded as base64) and the render-settings JSON file beside each one.

Run from anywhere: python3 scenes/make_scenes.py. The outputs are committed, so
this only needs re-running after a change here. Pure standard library.
"""
import base64
import json
import math
import os
import struct

HERE = os.path.dirname(os.path.abspath(__file__))


def quat_axis_angle(axis, degrees):
    x, y, z = axis
    n = math.sqrt(x * x + y * y + z * z)
    s = math.sin(math.radians(degrees) / 2.0) / n
    return [x * s, y * s, z * s, math.cos(math.radians(degrees) / 2.0)]


def quat_from_to(a, b):
    """Unit quaternion (x, y, z, w) rotating unit vector a onto unit vector b."""
    def norm(v):
        n = math.sqrt(sum(c * c for c in v))
        return [c / n for c in v]
    a, b = norm(a), norm(b)
    cx = a[1] * b[2] - a[2] * b[1]
    cy = a[2] * b[0] - a[0] * b[2]
    cz = a[0] * b[1] - a[1] * b[0]
    w = 1.0 + sum(x * y for x, y in zip(a, b))
    return norm([cx, cy, cz, w])


class Gltf:
    def __init__(self):
        self.data = bytearray()
        self.doc = {"asset": {"version": "2.0", "generator": "deepref scenes/make_scenes.py"},
                    "scene": 0, "scenes": [{"nodes": []}], "nodes": [], "meshes": [],
                    "materials": [], "accessors": [], "bufferViews": []}
        self.lights = []

    def _view(self, blob, target):
        while len(self.data) % 4:
            self.data.append(0)
        view = {"buffer": 0, "byteOffset": len(self.data), "byteLength": len(blob)}
        if target:
            view["target"] = target
        self.data.extend(blob)
        self.doc["bufferViews"].append(view)
        return len(self.doc["bufferViews"]) - 1

    def _accessor(self, values, kind, floats=True, target=None, minmax=False):
        width = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}[kind]
        flat = [c for v in values for c in (v if width > 1 else [v])]
        if floats:
            blob = struct.pack("<%df" % len(flat), *flat)
            component = 5126
        else:
            big = max(flat) > 65535
            blob = struct.pack("<%d%s" % (len(flat), "I" if big else "H"), *flat)
            component = 5125 if big else 5123
        acc = {"bufferView": self._view(blob, target), "componentType": component,
               "count": len(values), "type": kind}
        if minmax:
            acc["min"] = [min(v[i] for v in values) for i in range(width)]
            acc["max"] = [max(v[i] for v in values) for i in range(width)]
        self.doc["accessors"].append(acc)
        return len(self.doc["accessors"]) - 1

    def material(self, name, color, alpha_mode="OPAQUE", double_sided=False, emissive=None):
        m = {"name": name, "pbrMetallicRoughness": {"baseColorFactor": list(color), "metallicFactor": 0.0}}
        if alpha_mode != "OPAQUE":
            m["alphaMode"] = alpha_mode
        if double_sided:
            m["doubleSided"] = True
        if emissive:
            m["emissiveFactor"] = list(emissive)
        self.doc["materials"].append(m)
        return len(self.doc["materials"]) - 1

    def mesh(self, name, positions, normals, triangles, material):
        prim = {"attributes": {"POSITION": self._accessor(positions, "VEC3", target=34962, minmax=True),
                               "NORMAL": self._accessor(normals, "VEC3", target=34962)},
                "indices": self._accessor([i for t in triangles for i in t], "SCALAR", floats=False, target=34963),
                "material": material}
        self.doc["meshes"].append({"name": name, "primitives": [prim]})
        return len(self.doc["meshes"]) - 1

    def node(self, name, mesh=None, translation=None, rotation=None, scale=None, root=True, light=None):
        n = {"name": name}
        if mesh is not None:
            n["mesh"] = mesh
        if translation:
            n["translation"] = list(translation)
        if rotation:
            n["rotation"] = list(rotation)
        if scale:
            n["scale"] = list(scale)
        if light is not None:
            n["extensions"] = {"KHR_lights_punctual": {"light": light}}
        self.doc["nodes"].append(n)
        index = len(self.doc["nodes"]) - 1
        if root:
            self.doc["scenes"][0]["nodes"].append(index)
        return index

    def directional_light(self, name, direction, intensity=0.9, color=(1, 1, 1)):
        self.lights.append({"name": name, "type": "directional", "color": list(color), "intensity": intensity})
        return self.node(name, rotation=quat_from_to([0, 0, -1], direction), light=len(self.lights) - 1)

    def animate_translation(self, node, times, values):
        t = self._accessor(times, "SCALAR", minmax=False)
        self.doc["accessors"][t]["min"] = [min(times)]
        self.doc["accessors"][t]["max"] = [max(times)]
        v = self._accessor(values, "VEC3")
        self.doc.setdefault("animations", []).append({
            "name": "move", "samplers": [{"input": t, "output": v, "interpolation": "LINEAR"}],
            "channels": [{"sampler": 0, "target": {"node": node, "path": "translation"}}]})

    def save(self, name):
        doc = dict(self.doc)
        doc["buffers"] = [{"byteLength": len(self.data),
                           "uri": "data:application/octet-stream;base64," + base64.b64encode(bytes(self.data)).decode()}]
        if self.lights:
            doc["extensionsUsed"] = ["KHR_lights_punctual"]
            doc["extensions"] = {"KHR_lights_punctual": {"lights": self.lights}}
        if not doc["materials"]:
            del doc["materials"]
        with open(os.path.join(HERE, name + ".gltf"), "w") as f:
            json.dump(doc, f, separators=(",", ":"))
            f.write("\n")


def rect(x0, x1, y0, y1):
    """The rectangle [x0,x1] x [y0,y1] in the plane z = 0, facing +Z."""
    return ([(x0, y0, 0), (x1, y0, 0), (x1, y1, 0), (x0, y1, 0)], [(0, 0, 1)] * 4, [(0, 1, 2), (0, 2, 3)])


def box(hx, hy, hz):
    positions, normals, tris = [], [], []
    for axis in range(3):
        for sign in (1, -1):
            n = [0, 0, 0]
            n[axis] = sign
            u, v = [(1, 2), (2, 0), (0, 1)][axis]
            base = len(positions)
            for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                p = [0, 0, 0]
                p[axis] = sign
                p[u] = a * sign
                p[v] = b
                positions.append((p[0] * hx, p[1] * hy, p[2] * hz))
                normals.append(tuple(n))
            tris += [(base, base + 1, base + 2), (base, base + 2, base + 3)]
    return positions, normals, tris


def sphere(radius, stacks=12, slices=24):
    positions, normals, tris = [], [], []
    for i in range(stacks + 1):
        theta = math.pi * i / stacks
        for j in range(slices + 1):
            phi = 2 * math.pi * j / slices
            n = (math.sin(theta) * math.cos(phi), math.cos(theta), -math.sin(theta) * math.sin(phi))
            positions.append(tuple(radius * c for c in n))
            normals.append(n)
    for i in range(stacks):
        for j in range(slices):
            a = i * (slices + 1) + j
            b = a + slices + 1
            if i > 0:
                tris.append((a, b, a + 1))
            if i < stacks - 1:
                tris.append((a + 1, b, b + 1))
    return positions, normals, tris


def settings(name, body):
    body = dict(body)
    body["scene"] = name + ".gltf"
    with open(os.path.join(HERE, name + ".json"), "w") as f:
        json.dump(body, f, indent=2)
        f.write("\n")


RED, BLUE, GREEN = (1, 0.1, 0.1, 1), (0.1, 0.2, 1, 1), (0.2, 0.9, 0.3, 1)
EDGE_TILT = 12.0  # degrees: the squares' shared edge runs obliquely through the pixels


def overlap(name, abutting):
    """The paper's overlap cases: A (near red hides far blue, same edge), B (they abut along it)."""
    g = Gltf()
    red, blue = g.material("red", RED), g.material("blue", BLUE)
    near = g.mesh("near", *rect(-3, 0, -3, 3), red)
    far = g.mesh("far", *(rect(0, 3, -3, 3) if abutting else rect(-3, 0, -3, 3)), blue)
    tilt = quat_axis_angle((0, 0, 1), EDGE_TILT)
    g.node("near_square", near, translation=(0.03, 0, 0.5), rotation=tilt)
    g.node("far_square", far, translation=(0.03, 0, -0.5), rotation=tilt)
    g.save(name)
    settings(name, {"resolution": [48, 32], "shading": "unlit",
                    "camera": {"type": "orthographic", "position": [0, 0, 5], "target": [0, 0, 0], "ymag": 0.6}})


def intersecting_planes():
    g = Gltf()
    a, b = g.material("orange", (1, 0.5, 0.1, 1), double_sided=True), g.material("teal", (0.1, 0.7, 0.8, 1), double_sided=True)
    plane = rect(-1.2, 1.2, -0.9, 0.9)
    g.node("plane_a", g.mesh("plane_a", *plane, a), rotation=quat_axis_angle((0, 1, 0), 35))
    g.node("plane_b", g.mesh("plane_b", *plane, b), rotation=quat_axis_angle((0, 1, 0), -35))
    g.directional_light("sun", (-0.3, -0.5, -1.0))
    g.save("intersecting_planes")
    settings("intersecting_planes", {"resolution": [64, 48],
                                     "camera": {"position": [0.3, 2.6, 2.6], "target": [0, 0, 0], "yfovDegrees": 40}})


def transparent_sphere():
    g = Gltf()
    glass = g.material("glass", (0.4, 0.8, 1.0, 0.35), alpha_mode="BLEND", double_sided=True)
    crate = g.material("crate", (0.9, 0.6, 0.2, 1))
    g.node("sphere", g.mesh("sphere", *sphere(0.7), glass), translation=(0, 0, 0.6))
    g.node("box", g.mesh("box", *box(0.6, 0.6, 0.6), crate), translation=(0.35, 0, -1.0),
           rotation=quat_axis_angle((0, 1, 0), 30))
    g.directional_light("sun", (-0.4, -0.6, -1.0))
    g.save("transparent_sphere")
    settings("transparent_sphere", {"resolution": [64, 48],
                                    "camera": {"position": [0, 0.5, 4], "target": [0, 0, -0.2], "yfovDegrees": 40}})


def volume_object():
    g = Gltf()
    g.node("core", g.mesh("core", *sphere(0.55), g.material("core", (1, 0.45, 0.1, 1))))
    g.directional_light("sun", (-0.3, -0.6, -1.0))
    g.save("volume_object")
    settings("volume_object", {
        "resolution": [64, 48],
        "camera": {"position": [0, 0.6, 4], "target": [0, 0, 0], "yfovDegrees": 40},
        "volumes": [{"name": "fog", "shape": "box", "min": [-1.1, -1.0, -1.0], "max": [1.1, 1.0, 1.0],
                     "density": 0.7, "color": [0.55, 0.7, 1.0]}]})


def motion_blur():
    g = Gltf()
    mover = g.node("mover", g.mesh("cube", *box(0.4, 0.4, 0.4), g.material("cube", RED)), translation=(-1.5, 0, 0))
    g.animate_translation(mover, [0.0, 1.0], [(-1.5, 0, 0), (1.5, 0, 0)])
    g.node("backdrop", g.mesh("backdrop", *rect(-3, 3, -2, 2), g.material("grey", (0.6, 0.6, 0.6, 1))),
           translation=(0, 0, -1))
    g.directional_light("sun", (-0.3, -0.5, -1.0))
    g.save("motion_blur")
    settings("motion_blur", {"resolution": [64, 48], "shutter": {"open": 0.3, "close": 0.7},
                             "camera": {"position": [0, 0, 4], "target": [0, 0, 0], "yfovDegrees": 45}})


def depth_of_field():
    g = Gltf()
    ball = sphere(0.4, 10, 20)
    for i, (x, z, c) in enumerate([(-0.9, 1.5, RED), (0.0, 0.0, GREEN), (0.9, -2.5, BLUE)]):
        g.node("ball%d" % i, g.mesh("ball%d" % i, *ball, g.material("ball%d" % i, c)), translation=(x, 0, z))
    g.directional_light("sun", (-0.3, -0.5, -1.0))
    g.save("depth_of_field")
    settings("depth_of_field", {"resolution": [64, 48], "apertureRadius": 0.12, "focusDistance": 4.0,
                                "camera": {"position": [0, 0.3, 4], "target": [0, 0, 0], "yfovDegrees": 40}})


def demo():
    """Overlap, intersection, transparency, a volume with an object inside, motion blur."""
    g = Gltf()
    red, blue = g.material("red", RED), g.material("blue", BLUE)
    tilt = quat_axis_angle((0, 0, 1), EDGE_TILT)
    g.node("card_near", g.mesh("card_near", *rect(-0.5, 0.0, -0.6, 0.6), red), translation=(-2.2, 0.2, 0.3), rotation=tilt)
    g.node("card_far", g.mesh("card_far", *rect(-0.25, 0.5, -0.6, 0.6), blue), translation=(-2.2, 0.2, -0.3), rotation=tilt)
    plane = rect(-0.7, 0.7, -0.5, 0.5)
    g.node("wing_a", g.mesh("wing_a", *plane, g.material("orange", (1, 0.5, 0.1, 1), double_sided=True)),
           translation=(-0.8, 0.1, 0), rotation=quat_axis_angle((0, 1, 0), 35))
    g.node("wing_b", g.mesh("wing_b", *plane, g.material("teal", (0.1, 0.7, 0.8, 1), double_sided=True)),
           translation=(-0.8, 0.1, 0), rotation=quat_axis_angle((0, 1, 0), -35))
    g.node("glass", g.mesh("glass", *sphere(0.45), g.material("glass", (0.4, 0.8, 1.0, 0.35), "BLEND", True)),
           translation=(-0.15, -0.1, 1.0))
    g.node("core", g.mesh("core", *sphere(0.3), g.material("core", (1, 0.8, 0.1, 1))), translation=(1.9, 0.1, 0))
    mover = g.node("mover", g.mesh("cube", *box(0.25, 0.25, 0.25), g.material("green", GREEN)),
                   translation=(0.0, -0.9, 0.2))
    g.animate_translation(mover, [0.0, 1.0], [(-0.6, -0.9, 0.2), (1.0, -0.9, 0.2)])
    g.node("floor", g.mesh("floor", *rect(-4, 4, -2, 2), g.material("floor", (0.55, 0.55, 0.55, 1))),
           translation=(0, -1.2, 0), rotation=quat_axis_angle((1, 0, 0), -90))
    g.directional_light("sun", (-0.4, -0.7, -0.8))
    g.save("demo")
    settings("demo", {
        "resolution": [320, 180], "shutter": {"open": 0.0, "close": 0.5},
        "camera": {"position": [0, 0.9, 5.2], "target": [0, -0.1, 0], "yfovDegrees": 42},
        "volumes": [{"name": "fog", "shape": "sphere", "center": [1.9, 0.1, 0], "radius": 0.65,
                     "density": 1.2, "color": [0.6, 0.75, 1.0]}]})


if __name__ == "__main__":
    overlap("overlap_a", abutting=False)
    overlap("overlap_b", abutting=True)
    intersecting_planes()
    transparent_sphere()
    volume_object()
    motion_blur()
    depth_of_field()
    demo()
