#!/usr/bin/env python3
"""Give every triangle primitive of a .glb the attributes a production character carries.

Usage: python3 scripts/add_attributes.py in.glb out.glb

Python 3 standard library only, deterministic. For each primitive with float POSITION, NORMAL and
TEXCOORD_0 (tightly packed or strided), appended as new float accessors:

  * TEXCOORD_1 = 0.5 * TEXCOORD_0 + 0.25 (a second, lightmap-like set whose seams are TEXCOORD_0's);
  * COLOR_0 = (0.25 + 0.5 u, 0.25 + 0.5 v, 0.5, 1) from TEXCOORD_0 = (u, v), in [0, 1] when u, v are;
  * TANGENT = a unit vector orthogonal to NORMAL, w = +1 in even-numbered charts (faces connected
    through shared vertices) and -1 in odd ones, as mirrored charts have: a handedness seam where
    charts meet.

Both derived attributes are affine in TEXCOORD_0, so a simplifier that interpolates every
attribute with the same t keeps the relations exactly (tests/attributes_test.cpp checks them).
Each such primitive also gets a morph target ("swell": bumps along the vertex normal averaged
over the wedges at its position, 0.08 * (0.5 + 0.5 sin 6y) long, the same at every wedge of a
vertex), its mesh `weights` [0], and a new animation "swell" animates it from 0 to 1 on every node
that instances the mesh.
Every material gets an occlusion texture (a 1x1 PNG embedded in the buffer) read through
TEXCOORD_1, so a lost TEXCOORD_1 leaves a dangling reference.
"""
import base64
import json
import math
import struct
import sys

PNG_1X1 = base64.b64decode(
    "iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mNk+M9QDwADhgGAWjR9awAAAABJRU5ErkJggg==")


def read_glb(path):
    data = open(path, "rb").read()
    magic, _, _ = struct.unpack_from("<III", data, 0)
    if magic != 0x46546C67:
        sys.exit(path + ": not a .glb")
    json_len, _ = struct.unpack_from("<II", data, 12)
    doc = json.loads(data[20:20 + json_len])
    at = 20 + json_len
    bin_chunk = b""
    if at + 8 <= len(data):
        bin_len, _ = struct.unpack_from("<II", data, at)
        bin_chunk = data[at + 8:at + 8 + bin_len]
    return doc, bytearray(bin_chunk)


def write_glb(path, doc, bin_chunk):
    text = json.dumps(doc, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 4)
    bin_chunk += b"\0" * (-len(bin_chunk) % 4)
    total = 12 + 8 + len(text) + 8 + len(bin_chunk)
    with open(path, "wb") as f:
        f.write(struct.pack("<III", 0x46546C67, 2, total))
        f.write(struct.pack("<II", len(text), 0x4E4F534A) + text)
        f.write(struct.pack("<II", len(bin_chunk), 0x004E4942) + bytes(bin_chunk))


def floats(doc, bin_chunk, index, width):
    a = doc["accessors"][index]
    if a["componentType"] != 5126 or a.get("sparse"):
        return None
    view = doc["bufferViews"][a["bufferView"]]
    stride = view.get("byteStride", 4 * width)
    base = view.get("byteOffset", 0) + a.get("byteOffset", 0)
    return [struct.unpack_from("<%df" % width, bin_chunk, base + i * stride) for i in range(a["count"])]


def append(doc, bin_chunk, payload, target=None):
    bin_chunk += b"\0" * (-len(bin_chunk) % 4)
    view = {"buffer": 0, "byteOffset": len(bin_chunk), "byteLength": len(payload)}
    if target:
        view["target"] = target
    bin_chunk += payload
    doc["bufferViews"].append(view)
    return len(doc["bufferViews"]) - 1


def add_accessor(doc, bin_chunk, rows, kind):
    width = len(rows[0])
    payload = b"".join(struct.pack("<%df" % width, *r) for r in rows)
    view = append(doc, bin_chunk, payload, 34962)
    doc["accessors"].append({"bufferView": view, "componentType": 5126, "count": len(rows), "type": kind})
    return len(doc["accessors"]) - 1


def chart_signs(doc, bin_chunk, prim, count):
    """+1 / -1 per vertex by the parity of its chart (union-find over the triangles' vertices)."""
    if "indices" in prim:
        a = doc["accessors"][prim["indices"]]
        view = doc["bufferViews"][a["bufferView"]]
        fmt = {5121: "B", 5123: "H", 5125: "I"}[a["componentType"]]
        corners = struct.unpack_from("<%d%s" % (a["count"], fmt), bin_chunk, view.get("byteOffset", 0) + a.get("byteOffset", 0))
    else:
        corners = range(count)
    parent = list(range(count))

    def find(x):
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for i in range(0, len(corners) - 2, 3):
        r = find(corners[i])
        for c in corners[i + 1:i + 3]:
            parent[find(c)] = r
    chart = {}
    return [1.0 if chart.setdefault(find(v), len(chart)) % 2 == 0 else -1.0 for v in range(count)]


def tangent_of(n, w):
    # Orthogonal to n: cross with the axis n is least aligned with.
    axis = (1.0, 0.0, 0.0) if abs(n[0]) < 0.9 else (0.0, 1.0, 0.0)
    t = (n[1] * axis[2] - n[2] * axis[1], n[2] * axis[0] - n[0] * axis[2], n[0] * axis[1] - n[1] * axis[0])
    length = math.sqrt(sum(c * c for c in t)) or 1.0
    return (t[0] / length, t[1] / length, t[2] / length, w)


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    doc, bin_chunk = read_glb(sys.argv[1])
    if len(doc.get("buffers", [])) != 1 or "uri" in doc["buffers"][0]:
        sys.exit(sys.argv[1] + ": expected one buffer in the BIN chunk")
    changed = 0
    morphed = set()
    for mesh in doc.get("meshes", []):
        for prim in mesh["primitives"]:
            attrs = prim["attributes"]
            if prim.get("mode", 4) != 4 or not all(k in attrs for k in ("POSITION", "NORMAL", "TEXCOORD_0")):
                continue
            positions = floats(doc, bin_chunk, attrs["POSITION"], 3)
            normals = floats(doc, bin_chunk, attrs["NORMAL"], 3)
            uvs = floats(doc, bin_chunk, attrs["TEXCOORD_0"], 2)
            if positions is None or normals is None or uvs is None or prim.get("targets"):
                continue
            attrs["TEXCOORD_1"] = add_accessor(doc, bin_chunk, [(0.5 * u + 0.25, 0.5 * v + 0.25) for u, v in uvs], "VEC2")
            attrs["COLOR_0"] = add_accessor(
                doc, bin_chunk, [(0.25 + 0.5 * u, 0.25 + 0.5 * v, 0.5, 1.0) for u, v in uvs], "VEC4")
            attrs["TANGENT"] = add_accessor(
                doc, bin_chunk, [tangent_of(n, w) for n, w in zip(normals, chart_signs(doc, bin_chunk, prim, len(normals)))],
                "VEC4")
            summed = {}
            for x, n in zip(positions, normals):
                a = summed.setdefault(x, [0.0, 0.0, 0.0])
                for i in range(3):
                    a[i] += n[i]
            swell = []
            for x in positions:
                n = summed[x]
                length = math.sqrt(sum(c * c for c in n)) or 1.0
                k = 0.08 * (0.5 + 0.5 * math.sin(6.0 * x[1])) / length
                swell.append((k * n[0], k * n[1], k * n[2]))
            delta = add_accessor(doc, bin_chunk, swell, "VEC3")
            doc["accessors"][delta]["min"] = [min(d[i] for d in swell) for i in range(3)]
            doc["accessors"][delta]["max"] = [max(d[i] for d in swell) for i in range(3)]
            prim["targets"] = [{"POSITION": delta}]
            mesh["weights"] = [0.0]
            morphed.add(id(mesh))
            changed += 1
    if changed == 0:
        sys.exit(sys.argv[1] + ": no primitive with float POSITION, NORMAL and TEXCOORD_0")
    nodes = [i for i, n in enumerate(doc.get("nodes", [])) if "mesh" in n and id(doc["meshes"][n["mesh"]]) in morphed]
    times = add_accessor(doc, bin_chunk, [(0.0,), (1.0,)], "SCALAR")
    doc["accessors"][times].update({"min": [0.0], "max": [1.0]})
    doc["bufferViews"][-1].pop("target")
    weights = add_accessor(doc, bin_chunk, [(0.0,), (1.0,)], "SCALAR")
    doc["bufferViews"][-1].pop("target")
    doc.setdefault("animations", []).append({
        "name": "swell", "samplers": [{"input": times, "output": weights}],
        "channels": [{"sampler": 0, "target": {"node": n, "path": "weights"}} for n in nodes]})
    image_view = append(doc, bin_chunk, PNG_1X1)
    doc.setdefault("images", []).append({"bufferView": image_view, "mimeType": "image/png"})
    doc.setdefault("textures", []).append({"source": len(doc["images"]) - 1})
    for material in doc.get("materials", []):
        material["occlusionTexture"] = {"index": len(doc["textures"]) - 1, "texCoord": 1}
    doc["buffers"][0]["byteLength"] = len(bin_chunk) + (-len(bin_chunk) % 4)
    write_glb(sys.argv[2], doc, bin_chunk)


if __name__ == "__main__":
    main()
