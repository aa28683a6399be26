#!/usr/bin/env python3
"""Writes the glTF scenes and render-settings files of `deepref prove`.

Each proof glTF holds three glTF scenes over the same nodes: "AB" (both parts),
"A" and "B" (one part each), so that A and B can be rendered separately, merged
as deep files and compared with the joint render (docs/clustering.md, "The
proofs"). Settings files render with an orthographic camera and unlit shading,
so compositing is the only difference between the joint and the merged
result. Run from anywhere: python3 scenes/proofs/make_proof_scenes.py
"""
import base64
import json
import math
import os
import struct

HERE = os.path.dirname(os.path.abspath(__file__))


def edge_x(y):
    """The A/B edge: slanted and offset so that it crosses pixels at every coverage."""
    return 0.0123 + 0.1 * y


class Gltf:
    def __init__(self):
        self.data = bytearray()
        self.doc = {"asset": {"version": "2.0", "generator": "deepref make_proof_scenes.py"},
                    "buffers": [], "bufferViews": [], "accessors": [], "meshes": [],
                    "materials": [], "nodes": [], "scenes": []}

    def _accessor(self, values, fmt, comp, kind, count, target, minmax=None):
        while len(self.data) % 4:
            self.data.append(0)
        offset = len(self.data)
        self.data += struct.pack("<" + fmt * len(values), *values)
        self.doc["bufferViews"].append({"buffer": 0, "byteOffset": offset,
                                        "byteLength": len(self.data) - offset, "target": target})
        acc = {"bufferView": len(self.doc["bufferViews"]) - 1, "componentType": comp,
               "count": count, "type": kind}
        if minmax:
            acc["min"], acc["max"] = minmax
        self.doc["accessors"].append(acc)
        return len(self.doc["accessors"]) - 1

    def material(self, name, rgba, blend=False):
        m = {"name": name, "pbrMetallicRoughness": {"baseColorFactor": rgba, "metallicFactor": 0.0},
             "doubleSided": True}
        if blend:
            m["alphaMode"] = "BLEND"
        self.doc["materials"].append(m)
        return len(self.doc["materials"]) - 1

    def mesh(self, name, positions, normals, indices, material, mode=4):
        flat = [c for p in positions for c in p]
        lo = [min(p[i] for p in positions) for i in range(3)]
        hi = [max(p[i] for p in positions) for i in range(3)]
        pos = self._accessor(flat, "f", 5126, "VEC3", len(positions), 34962, (lo, hi))
        nrm = self._accessor([c for n in normals for c in n], "f", 5126, "VEC3", len(normals), 34962)
        idx = self._accessor(indices, "I", 5125, "SCALAR", len(indices), 34963)
        self.doc["meshes"].append({"name": name, "primitives": [
            {"attributes": {"POSITION": pos, "NORMAL": nrm}, "indices": idx, "material": material,
             "mode": mode}]})
        return len(self.doc["meshes"]) - 1

    def node(self, name, mesh, translation=None):
        n = {"name": name, "mesh": mesh}
        if translation:
            n["translation"] = translation
        self.doc["nodes"].append(n)
        return len(self.doc["nodes"]) - 1

    def animate_translation(self, node, times, values):
        t = self._accessor(times, "f", 5126, "SCALAR", len(times), None, ([min(times)], [max(times)]))
        v = self._accessor([c for p in values for c in p], "f", 5126, "VEC3", len(values), None)
        for view in self.doc["bufferViews"][-2:]:
            view.pop("target")
        self.doc.setdefault("animations", []).append({
            "name": "move", "samplers": [{"input": t, "output": v, "interpolation": "LINEAR"}],
            "channels": [{"sampler": 0, "target": {"node": node, "path": "translation"}}]})

    def write(self, path, scenes):
        # The camera the settings files also name: orthographic, 4:3, at z = 5 looking down -Z.
        self.doc["cameras"] = [{"name": "proofCamera", "type": "orthographic",
                                "orthographic": {"xmag": 4.0 / 3.0, "ymag": 1.0, "znear": 0.1, "zfar": 100.0}}]
        self.doc["nodes"].append({"name": "proofCameraNode", "camera": 0, "translation": [0.0, 0.0, 5.0]})
        camera = len(self.doc["nodes"]) - 1
        self.doc["scenes"] = [{"name": name, "nodes": nodes + [camera]} for name, nodes in scenes]
        self.doc["scene"] = 0
        self.doc["buffers"] = [{"byteLength": len(self.data), "uri": "data:application/octet-stream;base64," +
                                base64.b64encode(bytes(self.data)).decode("ascii")}]
        with open(path, "w") as f:
            json.dump(self.doc, f, indent=1)
            f.write("\n")


def quad(corners):
    """Two triangles over four corners given counter-clockwise; normal from the first three."""
    a, b, c = corners[0], corners[1], corners[2]
    u = [b[i] - a[i] for i in range(3)]
    v = [c[i] - a[i] for i in range(3)]
    n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
    length = math.sqrt(sum(x * x for x in n))
    n = [x / length for x in n]
    return corners, [n] * 4, [0, 1, 2, 0, 2, 3]


def sphere(center, radius, rings=16, segments=32):
    positions, normals, indices = [], [], []
    for i in range(rings + 1):
        theta = math.pi * i / rings
        for j in range(segments + 1):
            phi = 2 * math.pi * j / segments
            n = [math.sin(theta) * math.cos(phi), math.cos(theta), math.sin(theta) * math.sin(phi)]
            normals.append(n)
            positions.append([center[k] + radius * n[k] for k in range(3)])
    for i in range(rings):
        for j in range(segments):
            a = i * (segments + 1) + j
            b = a + segments + 1
            indices += [a, a + 1, b, a + 1, b + 1, b]
    return positions, normals, indices


def box(lo, hi):
    positions, normals, indices = [], [], []
    faces = [((0, 1, 2), 2, hi[2], 1), ((0, 1, 2), 2, lo[2], -1), ((1, 2, 0), 0, hi[0], 1),
             ((1, 2, 0), 0, lo[0], -1), ((2, 0, 1), 1, hi[1], 1), ((2, 0, 1), 1, lo[1], -1)]
    for (u, v, w), axis, value, sign in faces:
        base = len(positions)
        for du, dv in ((0, 0), (1, 0), (1, 1), (0, 1)):
            p = [0.0, 0.0, 0.0]
            p[u] = hi[u] if du else lo[u]
            p[v] = hi[v] if dv else lo[v]
            p[axis] = value
            positions.append(p)
            n = [0.0, 0.0, 0.0]
            n[axis] = float(sign)
            normals.append(n)
        # Corners run counter-clockwise in (u, v), and u x v = +w: that winding faces +axis.
        # A low-side face (sign -1) is wound the other way round so that it, too, faces outward.
        if sign > 0:
            indices += [base, base + 1, base + 2, base, base + 2, base + 3]
        else:
            indices += [base, base + 2, base + 1, base, base + 3, base + 2]
    return positions, normals, indices


def two_part_scene(name, part_a, part_b):
    g = Gltf()
    nodes = []
    for label, (mesh_name, geometry, rgba, blend) in (("A", part_a), ("B", part_b)):
        material = g.material(mesh_name + "_material", rgba, blend)
        mesh = g.mesh(mesh_name, *geometry, material)
        nodes.append(g.node(mesh_name, mesh))
    g.write(os.path.join(HERE, name + ".gltf"), [("AB", nodes), ("A", [nodes[0]]), ("B", [nodes[1]])])


def settings(name, gltf_scene, extra=None):
    s = {"scene": name + ".gltf", "gltfScene": gltf_scene, "resolution": [96, 72],
         "camera": {"type": "orthographic", "position": [0, 0, 5], "target": [0, 0, 0], "ymag": 1.0},
         "shading": "unlit"}
    if extra:
        s.update(extra)
    suffix = "" if gltf_scene == "AB" else "_" + gltf_scene.lower()
    with open(os.path.join(HERE, name + suffix + ".json"), "w") as f:
        json.dump(s, f, indent=1)
        f.write("\n")


def main():
    red, blue = [0.9, 0.15, 0.1, 1.0], [0.1, 0.25, 0.9, 1.0]
    y0, y1 = -1.2, 1.2
    left = quad([[-1.5, y0, 0.0], [edge_x(y0), y0, 0.0], [edge_x(y1), y1, 0.0], [-1.5, y1, 0.0]])
    right_far = quad([[edge_x(y0), y0, -0.5], [1.5, y0, -0.5], [1.5, y1, -0.5], [edge_x(y1), y1, -0.5]])
    left_far = quad([[-1.5, y0, -0.5], [edge_x(y0), y0, -0.5], [edge_x(y1), y1, -0.5], [-1.5, y1, -0.5]])
    # Abutting: A on the left of the edge, B (further away) on its right.
    two_part_scene("abut", ("nearLeft", left, red, False), ("farRight", right_far, blue, False))
    # Hiding: A near on the left, B far on the left too, exactly hidden by A along the same edge.
    two_part_scene("hide", ("nearLeft", left, red, False), ("farLeft", left_far, blue, False))
    # Intersecting planes crossing along the edge line: z = +-0.5 (x - edge_x(y)).
    def tilted(sign):
        return quad([[x, y, sign * 0.5 * (x - edge_x(y))] for x, y in
                     ((-1.5, y0), (1.5, y0), (1.5, y1), (-1.5, y1))])
    two_part_scene("intersect", ("tiltA", tilted(1), red, False), ("tiltB", tilted(-1), blue, False))
    # A sphere through another.
    two_part_scene("spheres", ("ballA", sphere([-0.3, 0.0, 0.0], 0.7), red, False),
                   ("ballB", sphere([0.35, 0.05, 0.1], 0.6), blue, False))
    # A transparent (BLEND, alpha 0.5) sphere over an opaque box.
    two_part_scene("transparent", ("glassBall", sphere([0.0, 0.0, 0.8], 0.6), [0.1, 0.8, 0.2, 0.5], True),
                   ("box", box([-0.8, -0.7, -1.0], [0.8, 0.7, -0.2]), [0.9, 0.6, 0.1, 1.0], False))
    # Two equal opaque spheres overlapping by about half their radius (centres 1.5 r apart),
    # their centre line at about 70 degrees to the view axis and tilted in y: the intersection
    # curve and both silhouettes cross pixels obliquely, where the surfaces are seen at grazing angles.
    two_part_scene("twin_spheres", ("twinA", sphere([-0.42, -0.05, 0.15], 0.6, 32, 64), red, False),
                   ("twinB", sphere([0.42, 0.05, -0.15], 0.6, 32, 64), blue, False))
    # A sloped plane (z = 1.5 x + 0.2 y, 56 degrees to the view) crossing a sphere.
    def sloped(x, y):
        return [x, y, 1.5 * x + 0.2 * y - 0.05]
    two_part_scene("plane_sphere", ("slopedPlane", quad([sloped(-1.5, y0), sloped(1.5, y0), sloped(1.5, y1),
                                                         sloped(-1.5, y1)]), red, False),
                   ("planeBall", sphere([0.1, 0.05, 0.0], 0.6, 32, 64), blue, False))
    for name in ("abut", "hide", "intersect", "spheres", "transparent", "twin_spheres", "plane_sphere"):
        for part in ("AB", "A", "B"):
            settings(name, part)

    # Motion blur: a subdivided cube (a micropolygon ball) moving across a static backdrop.
    g = Gltf()
    cube = box([-0.4, -0.4, -0.4], [0.4, 0.4, 0.4])
    ball = g.node("movingBall", g.mesh("ballMesh", cube[0], cube[1], cube[2], g.material("ballMaterial", red)))
    wall = g.node("wall", g.mesh("wallMesh", *quad([[-1.5, y0, -1.0], [1.5, y0, -1.0], [1.5, y1, -1.0],
                                                    [-1.5, y1, -1.0]]), g.material("wallMaterial", blue)))
    g.animate_translation(ball, [0.0, 1.0], [[-0.5, 0.0, 0.0], [0.5, 0.0, 0.0]])
    g.write(os.path.join(HERE, "motion.gltf"), [("AB", [ball, wall])])
    settings("motion", "AB", {"shutter": {"open": 0.0, "close": 1.0},
                              "subdivision": {"movingBall": {"scheme": "catmark", "shadingRate": 1.0}}})


if __name__ == "__main__":
    main()
