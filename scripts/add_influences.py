#!/usr/bin/env python3
"""Give every skinned primitive of a .glb 12 influences per vertex in three JOINTS_n/WEIGHTS_n sets.

Usage: python3 scripts/add_influences.py in.glb out.glb

Python 3 standard library only, deterministic. For each primitive with one JOINTS_0/WEIGHTS_0 set
(float weights), the file's influences keep 70% of the vertex's weight and the 8 skin joints
nearest to the vertex at bind (joint positions from the inverse bind matrices) that it does not
use yet share the other 30%, in proportion to 1 / (distance + 1 cm): a smoothed rig as some
exporters write it, JOINTS_0..2 (UNSIGNED_SHORT) and WEIGHTS_0..2 (float, summing to 1) appended as
new accessors. Dropping the third set moves vertices visibly in every pose.
"""
import math
import os
import struct
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from add_attributes import add_accessor, append, floats, read_glb, write_glb  # noqa: E402

SETS, EXTRA, KEEP = 3, 8, 0.7


def ints(doc, bin_chunk, index):
    a = doc["accessors"][index]
    fmt = {5121: "B", 5123: "H"}[a["componentType"]]
    view = doc["bufferViews"][a["bufferView"]]
    stride = view.get("byteStride", 4 * struct.calcsize(fmt))
    base = view.get("byteOffset", 0) + a.get("byteOffset", 0)
    return [struct.unpack_from("<4" + fmt, bin_chunk, base + i * stride) for i in range(a["count"])]


def joint_positions(doc, bin_chunk, skin):
    """Bind position of each joint: the point its inverse bind matrix takes to the origin."""
    out = []
    for m in floats(doc, bin_chunk, skin["inverseBindMatrices"], 16):
        r = [[m[c * 4 + row] for c in range(3)] for row in range(3)]  # column-major
        t = [m[12], m[13], m[14]]
        det = (r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1]) - r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0]) +
               r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0]))
        # p = -R^-1 t by Cramer's rule.
        p = []
        for k in range(3):
            rk = [row[:] for row in r]
            for row in range(3):
                rk[row][k] = -t[row]
            p.append((rk[0][0] * (rk[1][1] * rk[2][2] - rk[1][2] * rk[2][1]) -
                      rk[0][1] * (rk[1][0] * rk[2][2] - rk[1][2] * rk[2][0]) +
                      rk[0][2] * (rk[1][0] * rk[2][1] - rk[1][1] * rk[2][0])) / det)
        out.append(p)
    return out


def influences(pos, joints, weights, bind):
    """12 (joint, weight) pairs for one vertex, largest first, weights summing to 1 in float32."""
    own = {}
    for j, w in zip(joints, weights):
        if w > 0.0:
            own[j] = own.get(j, 0.0) + w
    total = sum(own.values())
    nearest = sorted((math.dist(pos, p), j) for j, p in enumerate(bind) if j not in own)[:EXTRA]
    inv = [(j, 1.0 / (d + 0.01)) for d, j in nearest]
    inv_total = sum(w for _, w in inv)
    pairs = [(j, KEEP * w / total) for j, w in own.items()] + [(j, (1.0 - KEEP) * w / inv_total) for j, w in inv]
    pairs.sort(key=lambda e: (-e[1], e[0]))
    pairs += [(0, 0.0)] * (4 * SETS - len(pairs))
    ws = [struct.unpack("<f", struct.pack("<f", w))[0] for _, w in pairs]
    ws[0] = 1.0 - sum(ws[1:])
    return [j for j, _ in pairs], ws


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    doc, bin_chunk = read_glb(sys.argv[1])
    changed = 0
    for node in doc.get("nodes", []):
        if "skin" not in node or "mesh" not in node:
            continue
        bind = joint_positions(doc, bin_chunk, doc["skins"][node["skin"]])
        for prim in doc["meshes"][node["mesh"]]["primitives"]:
            attrs = prim["attributes"]
            if "JOINTS_0" not in attrs or "JOINTS_1" in attrs or "POSITION" not in attrs:
                continue
            positions = floats(doc, bin_chunk, attrs["POSITION"], 3)
            weights = floats(doc, bin_chunk, attrs["WEIGHTS_0"], 4)
            if positions is None or weights is None:
                continue
            rows = [influences(p, j, w, bind) for p, j, w in zip(positions, ints(doc, bin_chunk, attrs["JOINTS_0"]), weights)]
            for s in range(SETS):
                payload = b"".join(struct.pack("<4H", *j[4 * s:4 * s + 4]) for j, _ in rows)
                view = append(doc, bin_chunk, payload, 34962)
                doc["accessors"].append({"bufferView": view, "componentType": 5123, "count": len(rows), "type": "VEC4"})
                attrs["JOINTS_%d" % s] = len(doc["accessors"]) - 1
                attrs["WEIGHTS_%d" % s] = add_accessor(doc, bin_chunk, [w[4 * s:4 * s + 4] for _, w in rows], "VEC4")
            changed += 1
    if not changed:
        sys.exit(sys.argv[1] + ": no skinned primitive with one JOINTS_0/WEIGHTS_0 set")
    doc["buffers"][0]["byteLength"] = len(bin_chunk) + (-len(bin_chunk) % 4)
    write_glb(sys.argv[2], doc, bin_chunk)
    print("%s: %d primitive(s) given %d influence sets" % (sys.argv[2], changed, SETS))


if __name__ == "__main__":
    main()
