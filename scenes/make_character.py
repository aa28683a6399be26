#!/usr/bin/env python3
"""Writes scenes/character.gltf and its settings files: an animated skinned character
over a set, for deformation motion blur and for compositing a character rendered apart
from its set (deepref prove's "character" row).

The character is a capped tube (1.6 units tall, 17 rings of 16 vertices) skinned to a
chain of four joints (hips, spine, chest, neck) with four influences per vertex; it walks
across the floor (the hips translate in x, bobbing) and sways like a wave (each joint
rotates about z, in a wave running up the chain), keyed every 0.1 s over 2 s, LINEAR.
The set: a floor, a back wall and two boxes, all single-sided, and a directional light.

glTF scenes: 0 "AB" (everything, the default), 1 "A" (the character alone), 2 "B" (the
set alone). Settings: scenes/character.json (shipped, lambert, motion-blurred) and
scenes/proofs/character.json, character_a.json, character_b.json (the prove row: joint,
character, set; unlit).

Run from anywhere: python3 scenes/make_character.py. Pure standard library.
"""
import base64
import json
import math
import os
import struct

HERE = os.path.dirname(os.path.abspath(__file__))

JOINT_Y = [0.0, 0.4, 0.8, 1.2]  # bind-pose heights of hips, spine, chest, neck
HEIGHT, RADIUS, RINGS, SEGMENTS = 1.6, 0.18, 17, 16
KEYS = [round(0.1 * k, 4) for k in range(21)]  # 0 .. 2 s


class Doc:
    def __init__(self):
        self.data = bytearray()
        self.doc = {"asset": {"version": "2.0", "generator": "deepref scenes/make_character.py"},
                    "scene": 0, "scenes": [], "nodes": [], "meshes": [], "materials": [],
                    "accessors": [], "bufferViews": []}

    def accessor(self, values, kind, component=5126, target=None, minmax=False):
        width = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}[kind]
        flat = [c for v in values for c in (v if width > 1 else [v])]
        fmt = {5126: "f", 5123: "H", 5121: "B"}[component]
        blob = struct.pack("<%d%s" % (len(flat), fmt), *flat)
        while len(self.data) % 4:
            self.data.append(0)
        view = {"buffer": 0, "byteOffset": len(self.data), "byteLength": len(blob)}
        if target:
            view["target"] = target
        self.data.extend(blob)
        self.doc["bufferViews"].append(view)
        acc = {"bufferView": len(self.doc["bufferViews"]) - 1, "componentType": component,
               "count": len(values), "type": kind}
        if minmax:
            acc["min"] = [min(v[i] if width > 1 else v for v in values) for i in range(width)]
            acc["max"] = [max(v[i] if width > 1 else v for v in values) for i in range(width)]
        self.doc["accessors"].append(acc)
        return len(self.doc["accessors"]) - 1

    def material(self, name, color):
        self.doc["materials"].append({"name": name, "pbrMetallicRoughness": {
            "baseColorFactor": list(color) + [1.0], "metallicFactor": 0.0}})
        return len(self.doc["materials"]) - 1

    def mesh(self, name, positions, normals, triangles, material, extra=None):
        attributes = {"POSITION": self.accessor(positions, "VEC3", target=34962, minmax=True),
                      "NORMAL": self.accessor(normals, "VEC3", target=34962)}
        attributes.update(extra or {})
        prim = {"attributes": attributes, "material": material,
                "indices": self.accessor([i for t in triangles for i in t], "SCALAR", 5123, target=34963)}
        self.doc["meshes"].append({"name": name, "primitives": [prim]})
        return len(self.doc["meshes"]) - 1

    def node(self, **fields):
        self.doc["nodes"].append({k: v for k, v in fields.items() if v is not None})
        return len(self.doc["nodes"]) - 1


def quat_z(radians):
    return [0.0, 0.0, math.sin(radians / 2), math.cos(radians / 2)]


def box(cx, cy, cz, hx, hy, hz, yaw=0.0):
    """A closed box, outward counter-clockwise faces, turned `yaw` radians about +Y."""
    c, s = math.cos(yaw), math.sin(yaw)
    def place(x, y, z):
        return (cx + c * x + s * z, cy + y, cz - s * x + c * z)
    def turn(x, y, z):
        return (c * x + s * z, y, -s * x + c * z)
    faces = [((1, 0, 0), (0, 1, 0)), ((-1, 0, 0), (0, 1, 0)), ((0, 1, 0), (0, 0, 1)),
             ((0, -1, 0), (0, 0, 1)), ((0, 0, 1), (1, 0, 0)), ((0, 0, -1), (1, 0, 0))]
    positions, normals, triangles = [], [], []
    for n, u in faces:
        v = (n[1] * u[2] - n[2] * u[1], n[2] * u[0] - n[0] * u[2], n[0] * u[1] - n[1] * u[0])
        base = len(positions)
        for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
            p = [n[i] + a * u[i] + b * v[i] for i in range(3)]
            positions.append(place(p[0] * hx, p[1] * hy, p[2] * hz))
            normals.append(turn(*n))
        triangles += [(base, base + 1, base + 2), (base, base + 2, base + 3)]
    return positions, normals, triangles


def tube():
    """The character in its bind pose: rings around +Y, a cap on top; joints and weights."""
    positions, normals, joints, weights, triangles = [], [], [], [], []
    for r in range(RINGS):
        y = HEIGHT * r / (RINGS - 1)
        radius = RADIUS * (1.0 - 0.35 * (y / HEIGHT) ** 2)
        for s in range(SEGMENTS):
            a = 2 * math.pi * s / SEGMENTS
            positions.append((radius * math.cos(a), y, -radius * math.sin(a)))
            normals.append((math.cos(a), 0.0, -math.sin(a)))
    top = len(positions)
    positions.append((0.0, HEIGHT, 0.0))
    normals.append((0.0, 1.0, 0.0))
    for r in range(RINGS - 1):
        for s in range(SEGMENTS):
            a, b = r * SEGMENTS + s, r * SEGMENTS + (s + 1) % SEGMENTS
            triangles += [(a, b, b + SEGMENTS), (a, b + SEGMENTS, a + SEGMENTS)]
    last = (RINGS - 1) * SEGMENTS
    for s in range(SEGMENTS):
        triangles.append((last + s, last + (s + 1) % SEGMENTS, top))
    for p in positions:
        w = [math.exp(-((p[1] - jy) / 0.3) ** 2) for jy in JOINT_Y]
        total = sum(w)
        w = [x / total for x in w]
        w[0] += 1.0 - sum(w)  # the four weights sum to 1 exactly in float arithmetic's reach
        joints.append((0, 1, 2, 3))
        weights.append(tuple(w))
    return positions, normals, joints, weights, triangles


def animation(doc, hips, chain):
    times = doc.accessor(KEYS, "SCALAR")
    doc.doc["accessors"][times]["min"] = [KEYS[0]]
    doc.doc["accessors"][times]["max"] = [KEYS[-1]]
    samplers, channels = [], []
    walk = [(-0.7 + 0.7 * t, 0.04 * abs(math.sin(2 * math.pi * t)), 0.0) for t in KEYS]
    samplers.append({"input": times, "output": doc.accessor(walk, "VEC3"), "interpolation": "LINEAR"})
    channels.append({"sampler": 0, "target": {"node": hips, "path": "translation"}})
    for k, node in enumerate(chain):
        sway = [quat_z(0.35 * math.sin(2 * math.pi * (t / 1.0) - 0.9 * (k + 1))) for t in KEYS]
        samplers.append({"input": times, "output": doc.accessor(sway, "VEC4"), "interpolation": "LINEAR"})
        channels.append({"sampler": len(samplers) - 1, "target": {"node": node, "path": "rotation"}})
    doc.doc["animations"] = [{"name": "walk_and_wave", "samplers": samplers, "channels": channels}]


def build():
    doc = Doc()
    skin_mat = doc.material("character", (0.9, 0.45, 0.15))
    positions, normals, joints, weights, triangles = tube()
    body = doc.mesh("character", positions, normals, triangles, skin_mat, {
        "JOINTS_0": doc.accessor(joints, "VEC4", 5121, target=34962),
        "WEIGHTS_0": doc.accessor(weights, "VEC4", target=34962)})
    # Joints: hips (root, walks), then spine, chest, neck, each 0.4 above its parent.
    neck = doc.node(name="neck", translation=[0.0, 0.4, 0.0])
    chest = doc.node(name="chest", translation=[0.0, 0.4, 0.0], children=[neck])
    spine = doc.node(name="spine", translation=[0.0, 0.4, 0.0], children=[chest])
    hips = doc.node(name="hips", translation=[-0.7, 0.0, 0.0], children=[spine])
    order = [hips, spine, chest, neck]
    ibm = []
    for y in JOINT_Y:  # inverse of the bind pose (a translation by y, the hips at x = 0)
        ibm.append((1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0.0, -y, 0, 1))
    doc.doc["skins"] = [{"name": "rig", "joints": order, "skeleton": hips,
                         "inverseBindMatrices": doc.accessor(ibm, "MAT4")}]
    character = doc.node(name="character", mesh=body, skin=0)
    animation(doc, hips, [spine, chest, neck])

    set_nodes = []
    floor = ([(-3.4, 0, 1.8), (3.4, 0, 1.8), (3.4, 0, -1.6), (-3.4, 0, -1.6)], [(0, 1, 0)] * 4, [(0, 1, 2), (0, 2, 3)])
    wall = ([(-3.4, 0, -1.6), (3.4, 0, -1.6), (3.4, 2.8, -1.6), (-3.4, 2.8, -1.6)], [(0, 0, 1)] * 4, [(0, 1, 2), (0, 2, 3)])
    pieces = [("floor", floor, (0.55, 0.55, 0.5)), ("wall", wall, (0.35, 0.45, 0.7)),
              ("crate", box(1.1, 0.3, -0.5, 0.3, 0.3, 0.3, 0.5), (0.3, 0.6, 0.25)),
              ("stool", box(-1.3, 0.2, 0.4, 0.25, 0.2, 0.25, -0.3), (0.7, 0.2, 0.25))]
    for name, (p, n, t), color in pieces:
        set_nodes.append(doc.node(name=name, mesh=doc.mesh(name, p, n, t, doc.material(name, color))))
    d = (-0.4, -1.0, -0.6)  # light travelling down, away from the camera and to the left
    length = math.sqrt(sum(c * c for c in d))
    d = [c / length for c in d]
    axis = (d[1], -d[0], 0.0)  # (0, 0, -1) x d
    s = math.sqrt(axis[0] ** 2 + axis[1] ** 2)
    angle = math.acos(-d[2])
    rot = [axis[0] / s * math.sin(angle / 2), axis[1] / s * math.sin(angle / 2), 0.0, math.cos(angle / 2)]
    light = doc.node(name="sun", rotation=rot, extensions={"KHR_lights_punctual": {"light": 0}})
    doc.doc["extensionsUsed"] = ["KHR_lights_punctual"]
    doc.doc["extensions"] = {"KHR_lights_punctual": {"lights": [
        {"name": "sun", "type": "directional", "color": [1, 1, 1], "intensity": 1.0}]}}
    doc.doc["scenes"] = [{"name": "AB", "nodes": [hips, character] + set_nodes + [light]},
                         {"name": "A", "nodes": [hips, character, light]},
                         {"name": "B", "nodes": set_nodes + [light]}]
    doc.doc["buffers"] = [{"byteLength": len(doc.data),
                           "uri": "data:application/octet-stream;base64," + base64.b64encode(bytes(doc.data)).decode()}]
    with open(os.path.join(HERE, "character.gltf"), "w") as f:
        json.dump(doc.doc, f, separators=(",", ":"))
        f.write("\n")


CAMERA = {"position": [0.4, 1.5, 4.3], "target": [0.0, 0.8, -0.4], "yfovDegrees": 38}
SHUTTER = {"open": 0.9, "close": 1.0}


def settings(path, fields):
    with open(os.path.join(HERE, path), "w") as f:
        json.dump(fields, f, indent=1)
        f.write("\n")


if __name__ == "__main__":
    build()
    settings("character.json", {"scene": "character.gltf", "resolution": [160, 120], "camera": CAMERA,
                                "shutter": SHUTTER})
    for suffix, scene in (("", "AB"), ("_a", "A"), ("_b", "B")):
        settings("proofs/character%s.json" % suffix, {
            "scene": "../character.gltf", "gltfScene": scene, "resolution": [96, 72], "camera": CAMERA,
            "shutter": SHUTTER, "shading": "unlit"})
