#!/usr/bin/env python3
"""Generate skelpm's hostile-input catalogue (tests/data/bad/) and odd-but-valid geometry (tests/data/odd/).

Usage: python3 scripts/make_bad_inputs.py [tests/data]

Python 3 standard library only, deterministic (same bytes on every run). Every file is built from
scratch here (no copied models), a few hundred bytes to a few KB each:

  * bad/gltf_*: glTF inputs pmbuild must refuse, each with one defect, built by mutating a tiny
    valid skinned model (a 4x4 quad grid over two joints, one clip);
  * bad/pm_*: skelpm containers (docs/format.md) whose SKELPM_progressive_mesh extension has one
    field out of range or inconsistent, built by mutating a tiny valid container written here by
    hand (3 triangles, one vertex split with one corner change; pm_valid.glb itself must load);
  * bad/manifest_*.json: damaged pmbuild batch manifests (out/pmbuild-manifest.json): a batch
    given one warns and rebuilds everything (tests/bad_input_test.cpp, BadManifest);
  * odd/*: valid but odd geometry the builder must simplify around (non-manifold edges, degenerate
    and duplicate faces, isolated vertices), and odd/odd_zero_area_mesh.glb, a model no triangle of
    which has area: valid, so it is passed through unsimplified with a warning.

tests/bad_input_test.cpp holds the expected message of every file: a new case needs a row there.
"""
import copy
import json
import math
import os
import struct
import sys

FLOAT, UBYTE, USHORT, UINT = 5126, 5121, 5123, 5125


class Doc:
    """A glTF document under construction: JSON dict plus one binary buffer."""

    def __init__(self):
        self.j = {"asset": {"version": "2.0", "generator": "skelpm make_bad_inputs.py"},
                  "buffers": [{"byteLength": 0}], "bufferViews": [], "accessors": []}
        self.bin = bytearray()

    def view(self, data, stride=None):
        while len(self.bin) % 4:
            self.bin.append(0)
        v = {"buffer": 0, "byteOffset": len(self.bin), "byteLength": len(data)}
        if stride:
            v["byteStride"] = stride
        self.bin += data
        self.j["bufferViews"].append(v)
        return len(self.j["bufferViews"]) - 1

    def accessor(self, fmt, component, values, type_, width, minmax=False):
        data = struct.pack("<%d%s" % (len(values), fmt), *values)
        a = {"bufferView": self.view(data), "componentType": component, "count": len(values) // width, "type": type_}
        if minmax:
            a["min"] = [min(values[i::width]) for i in range(width)]
            a["max"] = [max(values[i::width]) for i in range(width)]
        self.j["accessors"].append(a)
        return len(self.j["accessors"]) - 1

    def floats(self, values, type_, width, minmax=False):
        return self.accessor("f", FLOAT, values, type_, width, minmax)

    def copy(self):
        d = Doc()
        d.j = copy.deepcopy(self.j)
        d.bin = bytearray(self.bin)
        return d

    def glb(self):
        while len(self.bin) % 4:
            self.bin.append(0)
        self.j["buffers"][0]["byteLength"] = len(self.bin)
        text = json.dumps(self.j, separators=(",", ":")).encode()
        while len(text) % 4:
            text += b" "
        out = struct.pack("<III", 0x46546C67, 2, 12 + 8 + len(text) + (8 + len(self.bin) if self.bin else 0))
        out += struct.pack("<II", len(text), 0x4E4F534A) + text
        if self.bin:
            out += struct.pack("<II", len(self.bin), 0x004E4942) + bytes(self.bin)
        return out

    def patch_view(self, accessor, fmt, index, value):
        """Overwrites element `index` (of struct format fmt) of the data behind accessor/bufferView."""
        v = self.j["bufferViews"][accessor]
        off = v["byteOffset"] + index * struct.calcsize("<" + fmt)
        struct.pack_into("<" + fmt, self.bin, off, value)


# --------------------------------------------------------------------------------------- tiny skinned model

def skinned_grid(n=4, faces=None, positions=None, joints=None, weights=None):
    """n x n quads in the XY plane (x in [0, 1]), two joints (root at 0, child at x = 0.5), weights
    blending by x, a 'bend' clip rotating the child joint. Returns (Doc, accessor ids)."""
    d = Doc()
    if positions is None:
        positions = []
        for y in range(n + 1):
            for x in range(n + 1):
                positions += [x / n, y / n, 0.0]
    nv = len(positions) // 3
    if faces is None:
        faces = []
        for y in range(n):
            for x in range(n):
                a = y * (n + 1) + x
                faces += [a, a + 1, a + n + 2, a, a + n + 2, a + n + 1]
    if joints is None:
        joints = [0, 1, 0, 0] * nv
    if weights is None:
        weights = []
        for v in range(nv):
            t = min(1.0, max(0.0, positions[3 * v]))
            weights += [1.0 - t, t, 0.0, 0.0]
    ids = {}
    ids["pos"] = d.floats(positions, "VEC3", 3, minmax=True)
    ids["nrm"] = d.floats([0.0, 0.0, 1.0] * nv, "VEC3", 3)
    ids["jnt"] = d.accessor("B", UBYTE, joints, "VEC4", 4)
    ids["wgt"] = d.floats(weights, "VEC4", 4)
    ids["idx"] = d.accessor("H", USHORT, faces, "SCALAR", 1)
    ids["ibm"] = d.floats([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1,
                           1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, -0.5, 0, 0, 1], "MAT4", 16)
    ids["time"] = d.floats([0.0, 1.0], "SCALAR", 1, minmax=True)
    s = math.sin(0.25)
    ids["rot"] = d.floats([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, s, math.cos(0.25)], "VEC4", 4)
    d.j.update({
        "scene": 0,
        "scenes": [{"nodes": [0, 1]}],
        "nodes": [{"name": "grid", "mesh": 0, "skin": 0},
                  {"name": "root", "children": [2]},
                  {"name": "tip", "translation": [0.5, 0.0, 0.0]}],
        "meshes": [{"name": "grid", "primitives": [{
            "attributes": {"POSITION": ids["pos"], "NORMAL": ids["nrm"], "JOINTS_0": ids["jnt"],
                           "WEIGHTS_0": ids["wgt"]},
            "indices": ids["idx"], "mode": 4}]}],
        "skins": [{"joints": [1, 2], "inverseBindMatrices": ids["ibm"]}],
        "animations": [{"name": "bend", "channels": [{"sampler": 0, "target": {"node": 2, "path": "rotation"}}],
                        "samplers": [{"input": ids["time"], "output": ids["rot"], "interpolation": "LINEAR"}]}],
    })
    return d, ids


def prim(d):
    return d.j["meshes"][0]["primitives"][0]


def gltf_cases():
    base, ids = skinned_grid()
    valid = base.glb()
    cases = {}

    def case(name, mutate):
        d = base.copy()
        out = mutate(d)
        cases[name] = out if isinstance(out, (bytes, bytearray)) else d.glb()

    # Container level (GLB framing, JSON).
    cases["gltf_empty.glb"] = b""
    cases["gltf_truncated.glb"] = valid[: len(valid) // 2]
    cases["gltf_truncated_header.glb"] = valid[:10]
    cases["gltf_wrong_magic.glb"] = b"glTX" + valid[4:]
    cases["gltf_version_1_header.glb"] = valid[:4] + struct.pack("<I", 1) + valid[8:]
    jlen = struct.unpack_from("<I", valid, 12)[0]
    cases["gltf_json_chunk_past_end.glb"] = valid[:12] + struct.pack("<I", len(valid) * 4) + valid[16:]
    bin_at = 20 + jlen
    cases["gltf_bin_chunk_past_end.glb"] = valid[:bin_at] + struct.pack("<I", 0x7FFFFFF0) + valid[bin_at + 4:]
    cases["gltf_total_length_past_end.glb"] = valid[:8] + struct.pack("<I", len(valid) + 4096) + valid[12:]
    cases["gltf_json_garbage.gltf"] = b"{\"asset\": {\"version\": \"2.0\"}, \"meshes\": [ {"
    cases["gltf_json_not_object.gltf"] = b"[1, 2, 3]"

    # Accessors and buffers.
    case("gltf_accessor_past_bufferview.glb", lambda d: d.j["accessors"][ids["pos"]].update(byteOffset=200))
    case("gltf_accessor_count_past_bufferview.glb", lambda d: d.j["accessors"][ids["nrm"]].update(count=26))
    case("gltf_bufferview_past_buffer.glb", lambda d: d.j["bufferViews"][ids["idx"]].update(byteLength=100000))
    case("gltf_bufferview_missing.glb", lambda d: d.j["accessors"][ids["pos"]].update(bufferView=77))
    case("gltf_accessor_missing.glb", lambda d: prim(d)["attributes"].update(NORMAL=99))
    case("gltf_stride_too_small.glb", lambda d: d.j["bufferViews"][ids["pos"]].update(byteStride=4))
    case("gltf_position_wrong_type.glb", lambda d: d.j["accessors"][ids["pos"]].update(type="VEC2"))
    case("gltf_indices_float.glb", lambda d: d.j["accessors"][ids["idx"]].update(componentType=FLOAT, count=24))
    case("gltf_index_past_vertex_count.glb", lambda d: d.patch_view(ids["idx"], "H", 7, 99))
    case("gltf_indices_not_triangles.glb", lambda d: d.j["accessors"][ids["idx"]].update(count=95))
    case("gltf_unknown_mode.glb", lambda d: prim(d).update(mode=9))
    case("gltf_nan_position.glb", lambda d: d.patch_view(ids["pos"], "f", 4, float("nan")))
    case("gltf_inf_position.glb", lambda d: d.patch_view(ids["pos"], "f", 10, float("inf")))
    case("gltf_nan_normal.glb", lambda d: d.patch_view(ids["nrm"], "f", 2, float("nan")))
    case("gltf_normal_count_differs.glb", lambda d: d.j["accessors"][ids["nrm"]].update(count=20))
    case("gltf_sparse_index_past_count.glb", lambda d: sparse_past_count(d, ids))

    # Skins.
    def zero_weights(d):
        for k in range(4):
            d.patch_view(ids["wgt"], "f", 4 * 3 + k, 0.0)
    # Valid in practice (exporters write it): such vertices take their nearest weighted neighbour's.
    case("odd_weights_sum_zero.glb", zero_weights)

    def zero_weight_far(d):
        zero_weights(d)
        d.patch_view(ids["pos"], "f", 3 * 3, 1e17)  # vertex 3's x: within the importer's +-1e18
    # Found by fuzz_import (UBSan): a zero-weight vertex far from the weighted ones overflowed the
    # int cell index of the nearest-neighbour grid.
    case("odd_weights_sum_zero_far.glb", zero_weight_far)
    case("gltf_weight_negative.glb", lambda d: d.patch_view(ids["wgt"], "f", 4 * 5 + 1, -0.25))
    case("gltf_nan_weight.glb", lambda d: d.patch_view(ids["wgt"], "f", 4 * 2, float("nan")))
    case("gltf_joint_past_skin.glb", lambda d: d.patch_view(ids["jnt"], "B", 4 * 6 + 1, 7))
    case("gltf_ibm_wrong_count.glb", lambda d: d.j["accessors"][ids["ibm"]].update(count=1))
    case("gltf_ibm_missing_accessor.glb", lambda d: d.j["skins"][0].update(inverseBindMatrices=42))
    case("gltf_ibm_nan.glb", lambda d: d.patch_view(ids["ibm"], "f", 16 + 12, float("nan")))
    case("gltf_skin_no_joints.glb", lambda d: d.j["skins"][0].update(joints=[]))
    case("gltf_skin_joint_node_missing.glb", lambda d: d.j["skins"][0].update(joints=[1, 30]))
    case("gltf_skinned_without_joints.glb", lambda d: prim(d)["attributes"].pop("JOINTS_0"))
    case("gltf_node_skin_missing.glb", lambda d: d.j["nodes"][0].update(skin=3))

    # Node graph.
    def cycle(d):
        d.j["nodes"][2]["children"] = [1]
        d.j["scenes"][0]["nodes"] = [0]
    case("gltf_cyclic_nodes.glb", cycle)
    case("gltf_node_own_child.glb", lambda d: d.j["nodes"][2].update(children=[2]))
    case("gltf_node_two_parents.glb", lambda d: d.j["nodes"][0].update(children=[2]))
    case("gltf_node_child_missing.glb", lambda d: d.j["nodes"][1].update(children=[2, 12]))
    case("gltf_json_nan_literal.glb", lambda d: d.j["nodes"][2].update(translation=[0.5, float("nan"), 0.0]))
    case("gltf_scene_root_not_root.glb", lambda d: d.j["scenes"][0].update(nodes=[0, 2]))

    # Animations.
    case("gltf_anim_times_decrease.glb", lambda d: d.patch_view(ids["time"], "f", 1, -1.0))
    case("gltf_anim_sampler_missing.glb", lambda d: d.j["animations"][0]["channels"][0].update(sampler=4))
    case("gltf_anim_bad_interpolation.glb", lambda d: d.j["animations"][0]["samplers"][0].update(interpolation="SMOOTH"))

    # Absurd counts meant to exhaust memory: refused from the declared sizes, before allocating.
    case("gltf_absurd_accessor_count.glb", lambda d: d.j["accessors"][ids["pos"]].update(count=2000000000))
    case("gltf_absurd_index_count.glb", lambda d: d.j["accessors"][ids["idx"]].update(count=4294967295))
    case("gltf_absurd_sparse_count.glb", lambda d: absurd_sparse(d, ids))
    # Within the budget (1.2 GB) but not within its bufferView: refused before the array exists.
    case("gltf_count_past_view_within_budget.glb", lambda d: d.j["accessors"][ids["pos"]].update(count=100000000))
    case("gltf_absurd_buffer_length.glb", lambda d: d.j["buffers"][0].update(byteLength=1 << 40) or
         absurd_buffer(d))

    # Compressed input: a Draco extension whose stream is not one.
    def draco(d):
        d.j["extensionsUsed"] = ["KHR_draco_mesh_compression"]
        d.j["extensionsRequired"] = ["KHR_draco_mesh_compression"]
        p = prim(d)
        p["extensions"] = {"KHR_draco_mesh_compression": {"bufferView": ids["idx"], "attributes": {"POSITION": 0}}}
        for a in d.j["accessors"][: ids["idx"] + 1]:
            a.pop("bufferView")
    case("gltf_draco_not_a_stream.glb", draco)

    def meshopt(d):  # declared, nothing compressed: valid
        d.j["extensionsUsed"] = ["EXT_meshopt_compression"]
        d.j["extensionsRequired"] = ["EXT_meshopt_compression"]
    case("odd_meshopt_declared_unused.glb", meshopt)

    # Second round (issue 9): the JSON parse, numbers that overflow floats, dangling references.
    def deep_extras(d):
        d.j["extras"] = "@DEEP@"
        return reframe(d.glb(), lambda text: text.replace(b'"@DEEP@"', b"[" * 15000 + b"]" * 15000))
    case("gltf_json_deep_nesting.glb", deep_extras)
    case("gltf_negative_byteoffset.glb", lambda d: d.j["bufferViews"][ids["nrm"]].update(byteOffset=-12))
    case("gltf_node_translation_1e300.glb", lambda d: d.j["nodes"][2].update(translation=[1e300, 0.0, 0.0]))
    case("gltf_node_matrix_1e300.glb", lambda d: d.j["nodes"][1].update(
        matrix=[1e300, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]))

    def scale_chain(d):
        d.j["nodes"][1]["scale"] = [1e30, 1e30, 1e30]
        d.j["nodes"][2]["scale"] = [1e30, 1e30, 1e30]
    case("gltf_scale_chain_overflow.glb", scale_chain)
    case("gltf_position_3e38.glb", lambda d: d.patch_view(ids["pos"], "f", 9, 3e38))

    def anim_translation(d):
        # The tip slides by 3e38 on top of a root at 3e38: finite at rest, infinite in the clip.
        d.j["nodes"][1]["translation"] = [3e38, 0.0, 0.0]
        out = d.floats([0.0, 0.0, 0.0, 3e38, 0.0, 0.0], "VEC3", 3)
        d.j["animations"][0]["channels"][0]["target"]["path"] = "translation"
        d.j["animations"][0]["samplers"][0]["output"] = out
    case("gltf_anim_translation_overflow.glb", anim_translation)

    def anim_times(d):
        t = d.floats([-3e38, 3e38], "SCALAR", 1, minmax=True)
        d.j["animations"][0]["samplers"][0]["input"] = t
    case("gltf_anim_times_3e38.glb", anim_times)

    def cubic_tangents(d):
        # CUBICSPLINE translation keys (in-tangent, value, out-tangent) 1e30 s apart with tangents
        # of 3e38: the tangent scaled by the key interval overflows, and inf - inf is NaN.
        out = d.floats([3e38, 0.0, 0.0, 0.5, 0.0, 0.0, 3e38, 0.0, 0.0,
                        3e38, 0.0, 0.0, 0.5, 0.0, 0.0, 3e38, 0.0, 0.0], "VEC3", 3)
        t = d.floats([0.0, 1e30], "SCALAR", 1, minmax=True)
        d.j["animations"][0]["channels"][0]["target"]["path"] = "translation"
        smp = d.j["animations"][0]["samplers"][0]
        smp.update(input=t, output=out, interpolation="CUBICSPLINE")
    case("gltf_anim_cubic_tangents_3e38.glb", cubic_tangents)

    case("gltf_skin_skeleton_missing.glb", lambda d: d.j["skins"][0].update(skeleton=9))
    case("gltf_node_camera_missing.glb", lambda d: d.j["nodes"][0].update(camera=4))

    def texture_source(d):
        d.j["textures"] = [{"source": 5}]
        d.j["materials"] = [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]
        prim(d)["material"] = 0
    case("gltf_texture_source_missing.glb", texture_source)

    def material_texture(d):
        d.j["materials"] = [{"normalTexture": {"index": 3}}]
        prim(d)["material"] = 0
    case("gltf_material_texture_missing.glb", material_texture)

    def light(d):
        d.j["extensionsUsed"] = ["KHR_lights_punctual"]
        d.j["extensions"] = {"KHR_lights_punctual": {"lights": [{"type": "point"}]}}
        d.j["nodes"][1]["extensions"] = {"KHR_lights_punctual": {"light": 2}}
    case("gltf_light_missing.glb", light)

    # Nothing to simplify.
    def points_only(d):
        prim(d)["mode"] = 0
    case("gltf_no_triangles_points.glb", points_only)
    case("gltf_no_meshes.glb", lambda d: [d.j.pop("meshes"), d.j["nodes"][0].pop("mesh")])
    return cases


def external_cases():
    """.gltf files whose buffer or image names a file the importer must not read (or cannot)."""
    base, ids = skinned_grid()
    cases = {}
    import base64

    def gltf(buffer_uri=None, image_uri=None):
        d = base.copy()
        d.glb()  # pads the buffer, sets byteLength
        d.j["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64.b64encode(bytes(d.bin)).decode()
        if buffer_uri is not None:
            d.j["buffers"].append({"uri": buffer_uri, "byteLength": 16})
            d.j["bufferViews"].append({"buffer": 1, "byteOffset": 0, "byteLength": 16})
            d.j["images"] = [{"bufferView": len(d.j["bufferViews"]) - 1, "mimeType": "image/png"}]
        if image_uri is not None:
            d.j["images"] = [{"uri": image_uri}]
        return json.dumps(d.j, separators=(",", ":")).encode()
    cases["gltf_uri_parent_dirs.gltf"] = gltf("../../../../../../../../etc/passwd")
    cases["gltf_uri_percent_encoded.gltf"] = gltf("%2e%2e%2f%2e%2e%2f%2e%2e%2f%2e%2e%2f%2e%2e%2f%2e%2e%2fetc%2fpasswd")
    cases["gltf_uri_absolute.gltf"] = gltf("/etc/passwd")
    cases["gltf_uri_file_scheme.gltf"] = gltf("file:///etc/passwd")
    cases["gltf_uri_directory.gltf"] = gltf(".")
    cases["gltf_uri_missing.gltf"] = gltf("missing.bin")
    cases["gltf_uri_bad_percent.gltf"] = gltf("a%zz.bin")
    cases["gltf_image_uri_outside.gltf"] = gltf(image_uri="../../../secret.png")
    return cases


def sparse_past_count(d, ids):
    idx = d.view(struct.pack("<H", 200))
    val = d.view(struct.pack("<3f", 0.0, 0.0, 0.0))
    d.j["accessors"][ids["pos"]]["sparse"] = {
        "count": 1, "indices": {"bufferView": idx, "componentType": USHORT}, "values": {"bufferView": val}}


def absurd_sparse(d, ids):
    idx = d.view(struct.pack("<H", 0))
    val = d.view(struct.pack("<3f", 0.0, 0.0, 0.0))
    d.j["accessors"][ids["pos"]]["sparse"] = {
        "count": 1500000000, "indices": {"bufferView": idx, "componentType": USHORT}, "values": {"bufferView": val}}


def reframe(glb, edit):
    """The GLB with its JSON chunk replaced by edit(JSON text), lengths recomputed."""
    jlen = struct.unpack_from("<I", glb, 12)[0]
    text = edit(glb[20:20 + jlen].rstrip(b" "))
    while len(text) % 4:
        text += b" "
    rest = glb[20 + jlen:]
    return (struct.pack("<III", 0x46546C67, 2, 20 + len(text) + len(rest)) +
            struct.pack("<II", len(text), 0x4E4F534A) + text + rest)


def absurd_buffer(d):
    # glb() rewrites byteLength from the data: emit the JSON by hand.
    out = d.glb()
    jlen = struct.unpack_from("<I", out, 12)[0]
    j = json.loads(out[20:20 + jlen])
    j["buffers"][0]["byteLength"] = 1 << 40
    text = json.dumps(j, separators=(",", ":")).encode()
    while len(text) % 4:
        text += b" "
    rest = out[20 + jlen:]
    return struct.pack("<III", 0x46546C67, 2, 20 + len(text) + len(rest)) + struct.pack("<II", len(text), 0x4E4F534A) + text + rest


# --------------------------------------------------------------------------------------- tiny container

NO_PARENT = 0xFFFFFFFF


def container():
    """A valid skelpm container written by hand (docs/format.md): wedges w0..w4, faces
    A = (0 1 2), C = (0 2 3) at level 0; split 0 moves corner 4 (C's second corner) from w2 to w4 and
    adds face (0 2 4). Finest level: (0 1 2) (0 4 3) (0 2 4)."""
    d = Doc()
    positions = [0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 0.5, 1.5, 0]
    weights = [1, 0, 0, 0, 0.5, 0.5, 0, 0, 0.25, 0.75, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0]
    ids = {}
    ids["pos"] = d.floats(positions, "VEC3", 3, minmax=True)
    ids["jnt"] = d.accessor("B", UBYTE, [0, 1, 0, 0] * 5, "VEC4", 4)
    ids["wgt"] = d.floats(weights, "VEC4", 4)
    ids["idx"] = d.accessor("H", USHORT, [0, 1, 2, 0, 4, 3, 0, 2, 4], "SCALAR", 1)
    ids["ibm"] = d.floats([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1,
                           1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, -1, 0, 1], "MAT4", 16)

    def u32(values, fmt="I"):
        return d.view(struct.pack("<%d%s" % (len(values), fmt), *values))
    ext = {
        "version": "1.0",
        "poses": [{"kind": "bind"}, {"kind": "extreme", "joint": -1, "axis": 0, "angle": 0.5}],
        "domains": [{
            "skin": 0, "vsplitCount": 1, "influenceSets": 1,
            "primitives": [{"mesh": 0, "primitive": 0, "baseWedges": 4, "baseFaces": 2}],
            "baseIndices": u32([0, 1, 2, 0, 2, 3]),
            "cornerOffsets": u32([0, 1]),
            "corners": u32([4, 2, 4]),
            "faceOffsets": u32([0, 1]),
            "faces": u32([0, 2, 4]),
            "errors": u32([0.05], "f"),
            "parents": u32([NO_PARENT, NO_PARENT, NO_PARENT, NO_PARENT, 2]),
        }],
    }
    d.j.update({
        "scene": 0,
        "scenes": [{"nodes": [0, 1]}],
        "nodes": [{"name": "patch", "mesh": 0, "skin": 0},
                  {"name": "root", "children": [2]},
                  {"name": "top", "translation": [0.0, 1.0, 0.0]}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": ids["pos"], "JOINTS_0": ids["jnt"],
                                                   "WEIGHTS_0": ids["wgt"]},
                                    "indices": ids["idx"], "mode": 4}]}],
        "skins": [{"joints": [1, 2], "inverseBindMatrices": ids["ibm"]}],
        "extensionsUsed": ["SKELPM_progressive_mesh"],
        "extensions": {"SKELPM_progressive_mesh": ext},
    })
    return d, ids


def container_cases():
    base, ids = container()
    cases = {"pm_valid.glb": base.copy().glb()}

    def ext(d):
        return d.j["extensions"]["SKELPM_progressive_mesh"]

    def dom(d):
        return ext(d)["domains"][0]

    def case(name, mutate):
        d = base.copy()
        mutate(d)
        cases[name] = d.glb()

    def patch_field(field, index, value, fmt="I"):
        def f(d):
            d.patch_view(dom(d)[field], fmt, index, value)
        return f

    case("pm_version_major_3.glb", lambda d: ext(d).update(version="3.0"))
    case("pm_version_not_major_minor.glb", lambda d: ext(d).update(version="1"))
    case("pm_version_missing.glb", lambda d: ext(d).pop("version"))
    case("pm_version_trailing_space.glb", lambda d: ext(d).update(version="1.0 "))
    case("pm_version_plus_sign.glb", lambda d: ext(d).update(version="+1.0"))
    case("pm_skin_out_of_range.glb", lambda d: dom(d).update(skin=5))
    case("pm_skin_disagrees.glb", lambda d: dom(d).update(skin=-1))
    case("pm_vsplit_count_negative.glb", lambda d: dom(d).update(vsplitCount=-3))
    case("pm_vsplit_count_inconsistent.glb", lambda d: dom(d).update(vsplitCount=2))
    case("pm_vsplit_count_absurd.glb", lambda d: dom(d).update(vsplitCount=2147483646))
    case("pm_vsplit_count_not_integer.glb", lambda d: dom(d).update(vsplitCount=1.5))
    case("pm_influence_sets_5.glb", lambda d: dom(d).update(influenceSets=5))
    case("pm_influence_sets_disagree.glb", lambda d: dom(d).update(influenceSets=2))
    case("pm_primitives_empty.glb", lambda d: dom(d).update(primitives="none"))
    case("pm_mesh_out_of_range.glb", lambda d: dom(d)["primitives"][0].update(mesh=3))
    case("pm_primitive_out_of_range.glb", lambda d: dom(d)["primitives"][0].update(primitive=1))
    case("pm_primitive_twice.glb", lambda d: dom(d)["primitives"].append(dict(dom(d)["primitives"][0])))
    case("pm_base_wedges_past_wedges.glb", lambda d: dom(d)["primitives"][0].update(baseWedges=6))
    case("pm_base_faces_past_faces.glb", lambda d: dom(d)["primitives"][0].update(baseFaces=4))
    case("pm_base_faces_missing.glb", lambda d: dom(d)["primitives"][0].pop("baseFaces"))
    case("pm_bufferview_out_of_range.glb", lambda d: dom(d).update(baseIndices=99))
    case("pm_bufferview_none_for_data.glb", lambda d: dom(d).update(faces=-1))
    case("pm_bufferview_wrong_length.glb", lambda d: dom(d).update(faces=dom(d)["corners"] - 1))
    case("pm_bufferview_strided.glb", lambda d: d.j["bufferViews"][dom(d)["corners"]].update(byteStride=8))
    case("pm_base_index_outside_primitive.glb", patch_field("baseIndices", 5, 9))
    case("pm_corner_offsets_not_zero.glb", patch_field("cornerOffsets", 0, 1))
    case("pm_corner_not_live.glb", patch_field("corners", 0, 7))
    case("pm_corner_coarse_mismatch.glb", patch_field("corners", 1, 1))
    case("pm_corner_fine_outside.glb", patch_field("corners", 2, 11))
    case("pm_face_offsets_past_faces.glb", patch_field("faceOffsets", 1, 2))
    case("pm_face_wedge_out_of_range.glb", patch_field("faces", 2, 99))
    case("pm_error_nan.glb", patch_field("errors", 0, float("nan"), "f"))
    case("pm_error_negative.glb", patch_field("errors", 0, -1.0, "f"))
    case("pm_parent_out_of_range.glb", patch_field("parents", 4, 5))
    case("pm_finest_differs_from_indices.glb", lambda d: d.patch_view(ids["idx"], "H", 4, 3) or
         d.patch_view(ids["idx"], "H", 5, 4))
    case("pm_weights_not_normalised.glb", lambda d: d.patch_view(ids["wgt"], "f", 4 * 1 + 1, 0.25))
    case("pm_pose_unknown_kind.glb", lambda d: ext(d)["poses"].append({"kind": "dance"}))
    case("pm_pose_axis_out_of_range.glb", lambda d: ext(d)["poses"][1].update(axis=3))
    case("pm_pose_joint_out_of_range.glb", lambda d: ext(d)["poses"][1].update(joint=2))
    case("pm_pose_clip_without_clips.glb", lambda d: ext(d)["poses"].append({"kind": "frame", "clip": 0, "time": 0.5}))
    case("pm_domains_not_array.glb", lambda d: ext(d).update(domains={"skin": 0}))
    return cases


# --------------------------------------------------------------------------------------- manifests
def manifest_cases():
    """pmbuild-manifest.json files a batch must survive: each is a warning, every file rebuilt."""
    entry = '{"builder":"pmbuild 0.1.0","input":"in/hand.glb","options":"frames=30"}'
    return {
        "manifest_empty.json": b"",
        "manifest_syntax_error.json": ('{"hand.glb":' + entry[:-1]).encode(),
        "manifest_not_object.json": b'["hand.glb"]\n',
        "manifest_entry_not_object.json": b'{"hand.glb":"in/hand.glb"}\n',
        # nlohmann's value("input", "") threw type_error.302 on this and the batch ended.
        "manifest_field_wrong_type.json": b'{"hand.glb":{"builder":"pmbuild 0.1.0","input":42,"options":"frames=30"}}\n',
        # Deeper than the JSON gate's 128 levels, in a field the reader does not know.
        "manifest_deep_nesting.json": ('{"hand.glb":{"extras":' + "[" * 1000 + "]" * 1000 + "}}\n").encode(),
        # Written back with one more space per level, 1000 levels took 1 MB (40000 took 1.6 GB).
        "manifest_deep_entry.json": ('{"old.glb":' + "[" * 1000 + "]" * 1000 + "}\n").encode(),
        "manifest_not_utf8.json": b'{"hand\xff.glb":' + entry.encode() + b"}\n",
        "manifest_trailing_garbage.json": ('{"hand.glb":' + entry + "}\n}").encode(),
    }


# --------------------------------------------------------------------------------------- odd but valid

def odd_cases():
    n = 6
    cases = {}

    def grid(faces_extra=(), positions_extra=()):
        pos = []
        for y in range(n + 1):
            for x in range(n + 1):
                pos += [x / n, y / n, 0.0]
        faces = []
        for y in range(n):
            for x in range(n):
                a = y * (n + 1) + x
                faces += [a, a + 1, a + n + 2, a, a + n + 2, a + n + 1]
        return pos + list(positions_extra), faces + list(faces_extra)

    nv = (n + 1) ** 2
    # A fin: two extra triangles on the grid's edge (0, 8), so three faces share that edge.
    pos, faces = grid(positions_extra=[0.1, 0.1, 0.5, 0.1, 0.1, -0.5], faces_extra=[0, n + 2, nv, n + 2, 0, nv + 1])
    cases["odd_non_manifold_edges.glb"] = skinned_grid(positions=pos, faces=faces)[0].glb()
    # Repeated-index faces and a zero-area sliver (three collinear grid vertices).
    pos, faces = grid(faces_extra=[3, 3, 4, 10, 11, 10, 0, 1, 2])
    cases["odd_degenerate_faces.glb"] = skinned_grid(positions=pos, faces=faces)[0].glb()
    pos, faces = grid()
    cases["odd_duplicate_faces.glb"] = skinned_grid(positions=pos, faces=faces + faces[:18])[0].glb()
    pos, faces = grid(positions_extra=[2.0, 2.0, 2.0, -1.0, 3.0, 0.5, 0.3, 0.3, 0.3])
    cases["odd_isolated_vertices.glb"] = skinned_grid(positions=pos, faces=faces)[0].glb()
    # Every vertex on one line and bound to one joint: no triangle has area in any pose.
    pos = []
    for y in range(n + 1):
        for x in range(n + 1):
            pos += [(x + y) / (2 * n), 0.0, 0.0]
    rigid = [1.0, 0.0, 0.0, 0.0] * nv
    cases["odd_zero_area_mesh.glb"] = skinned_grid(positions=pos, faces=grid()[1], weights=rigid)[0].glb()
    return cases


def main():
    root = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "tests", "data")
    odd = odd_cases()
    gltf = gltf_cases()
    # Cases named odd_ are variations of the bad catalogue's base document that are valid.
    odd.update({k: v for k, v in gltf.items() if k.startswith("odd_")})
    gltf = {k: v for k, v in gltf.items() if not k.startswith("odd_")}
    bad = {**gltf, **external_cases(), **container_cases(), **manifest_cases()}
    for sub, cases in (("bad", bad), ("odd", odd)):
        folder = os.path.join(root, sub)
        os.makedirs(folder, exist_ok=True)
        for old in os.listdir(folder):
            # fuzz_*: inputs the fuzzers found, committed as they were found, not generated here.
            if (old.endswith((".glb", ".gltf")) or old.startswith("manifest_")) and not old.startswith("fuzz_"):
                os.remove(os.path.join(folder, old))
        for name, data in sorted(cases.items()):
            with open(os.path.join(folder, name), "wb") as f:
                f.write(data)
        print("%s: %d files" % (folder, len(cases)))


if __name__ == "__main__":
    main()
