#!/usr/bin/env python3
"""Generate a multi-part robot as glTF 2.0 binary (.glb): the case of a model of many domains.

Usage: python3 scripts/make_robot.py assets/robot.glb
       python3 scripts/make_robot.py --extras robot_extras.glb   (the tests make this one)

Python 3 standard library only (shares make_hand.py's glTF helpers); deterministic output.

Model (world units: metres, 1.8 m tall, +Y up, T pose, facing +Z):
  * a skeleton of 17 joints (hips -> spine -> chest -> neck -> head, shoulders -> elbows -> wrists,
    hips -> knees -> ankles) under a node "Robot" scaled x100, so every joint and rigid part below it
    is authored in units of 1/100 of the world's;
  * 15 rigid parts (superellipsoids: rounded boxes and cylinders of very different sizes and
    tessellations, from a 36-triangle hand to a 520-triangle head), each a mesh on a node that hangs
    from a joint: their mesh units are centimetres of the world;
  * 4 skinned parts (corrugated bellows over the elbows and knees, open tubes), each with its own
    skin over the whole skeleton, weighted smoothly from the upper to the lower joint; their bind
    space is the world (inverse bind matrices undo the x100);
  * materials orange, grey and black; one clip "walk" (2 s, LINEAR rotations).

--extras adds what real characters of many parts bring (the tests build it at test time):
  * two skinned gloves whose own nodes hang from the wrists and are scaled x100 themselves (glTF
    ignores a skinned mesh's node transform: only their joints place them), authored like the rigid
    parts in 1/100 of the world, with inverse bind matrices that keep the x100;
  * two eyes and a visor slit on the helmet: small open patches of 2-8 triangles, the first parts
    one budget over the whole model would spend entirely;
  * a morph target "open" on the helmet (a rigid part), driven by a weights channel in "walk".
"""
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from make_hand import Bin, add, cross, dot, quat_axis_angle, smoothstep, sub, write_glb  # noqa: E402

ROOT_SCALE = 100.0
FLOAT, USHORT, UBYTE = 5126, 5123, 5121  # glTF component types

# name, parent, world position (metres) at rest
JOINTS = [
    ('hips', None, (0.0, 1.0, 0.0)),
    ('spine', 'hips', (0.0, 1.15, 0.0)),
    ('chest', 'spine', (0.0, 1.35, 0.0)),
    ('neck', 'chest', (0.0, 1.55, 0.0)),
    ('head', 'neck', (0.0, 1.62, 0.0)),
]
for side, sx in (('l', 1.0), ('r', -1.0)):
    JOINTS += [
        ('shoulder_' + side, 'chest', (0.22 * sx, 1.48, 0.0)),
        ('elbow_' + side, 'shoulder_' + side, (0.50 * sx, 1.48, 0.0)),
        ('wrist_' + side, 'elbow_' + side, (0.76 * sx, 1.48, 0.0)),
        ('hip_' + side, 'hips', (0.11 * sx, 0.95, 0.0)),
        ('knee_' + side, 'hip_' + side, (0.11 * sx, 0.52, 0.0)),
        ('ankle_' + side, 'knee_' + side, (0.11 * sx, 0.10, 0.0)),
    ]
JOINT_INDEX = {name: i for i, (name, _, _) in enumerate(JOINTS)}
ORANGE, GREY, BLACK = 0, 1, 2

# Rigid parts: name, joint, material, centre (m), half extents (m), pole axis (0 x, 1 y, 2 z),
# exponents (along the pole, around it: small = boxy, 1 = round), segments around, rings.
PARTS = [
    ('pelvis', 'hips', GREY, (0.0, 1.0, 0.0), (0.17, 0.08, 0.10), 1, (0.7, 0.7), 14, 8),
    ('torso', 'chest', ORANGE, (0.0, 1.33, 0.0), (0.21, 0.18, 0.12), 1, (0.6, 0.7), 20, 11),
    ('helmet', 'head', ORANGE, (0.0, 1.75, 0.0), (0.11, 0.12, 0.11), 1, (0.8, 0.9), 20, 14),
]
for side, sx in (('l', 1.0), ('r', -1.0)):
    PARTS += [
        ('upper_arm_' + side, 'shoulder_' + side, ORANGE, (0.35 * sx, 1.48, 0.0), (0.11, 0.05, 0.05), 0, (0.6, 1.0), 16, 10),
        ('forearm_' + side, 'elbow_' + side, GREY, (0.64 * sx, 1.48, 0.0), (0.09, 0.045, 0.045), 0, (0.6, 1.0), 12, 8),
        ('hand_' + side, 'wrist_' + side, GREY, (0.82 * sx, 1.48, 0.0), (0.05, 0.02, 0.04), 0, (0.8, 0.8), 6, 4),
        ('thigh_' + side, 'hip_' + side, ORANGE, (0.11 * sx, 0.75, 0.0), (0.07, 0.15, 0.07), 1, (0.6, 1.0), 16, 10),
        ('shin_' + side, 'knee_' + side, GREY, (0.11 * sx, 0.31, 0.0), (0.06, 0.16, 0.06), 1, (0.6, 1.0), 12, 9),
        ('foot_' + side, 'ankle_' + side, BLACK, (0.11 * sx, 0.05, 0.05), (0.06, 0.05, 0.12), 2, (0.7, 0.7), 8, 6),
    ]

# Skinned bellows: name, upper joint, lower joint, start and end (m), radius (m), segments around, rings.
BELLOWS = []
for side, sx in (('l', 1.0), ('r', -1.0)):
    BELLOWS += [
        ('elbow_bellows_' + side, 'shoulder_' + side, 'elbow_' + side, (0.43 * sx, 1.48, 0.0), (0.57 * sx, 1.48, 0.0), 0.052, 12, 16),
        ('knee_bellows_' + side, 'hip_' + side, 'knee_' + side, (0.11 * sx, 0.62, 0.0), (0.11 * sx, 0.42, 0.0), 0.068, 12, 16),
    ]


def spow(c, e):
    return math.copysign(abs(c) ** e, c)


def superellipsoid(centre, half, axis, exps, n_around, n_rings):
    """Closed superellipsoid, pole along `axis`: (positions, triangles), outward winding."""
    e_pole, e_round = exps
    others = [a for a in range(3) if a != axis]
    pos = []

    def point(along, p, q):
        v = [0.0, 0.0, 0.0]
        v[axis] = along
        v[others[0]], v[others[1]] = p, q
        return tuple(centre[k] + half[k] * v[k] for k in range(3))

    pos.append(point(-1.0, 0.0, 0.0))
    for r in range(1, n_rings):
        phi = -math.pi / 2 + math.pi * r / n_rings
        cv, sv = spow(math.cos(phi), e_pole), spow(math.sin(phi), e_pole)
        for i in range(n_around):
            th = 2.0 * math.pi * i / n_around
            pos.append(point(sv, cv * spow(math.cos(th), e_round), cv * spow(math.sin(th), e_round)))
    pos.append(point(1.0, 0.0, 0.0))
    top = len(pos) - 1

    def ring(r, i):
        return 1 + (r - 1) * n_around + i % n_around

    tris = []
    for i in range(n_around):
        tris.append((0, ring(1, i + 1), ring(1, i)))
        tris.append((top, ring(n_rings - 1, i), ring(n_rings - 1, i + 1)))
    for r in range(1, n_rings - 1):
        for i in range(n_around):
            a, b, c, d = ring(r, i), ring(r, i + 1), ring(r + 1, i + 1), ring(r + 1, i)
            tris += [(a, b, c), (a, c, d)]
    return pos, orient(pos, tris)


def orient(pos, tris):
    """Flips every triangle when the closed surface encloses negative volume about its centroid."""
    n = float(len(pos))
    cen = tuple(sum(p[k] for p in pos) / n for k in range(3))
    vol = sum(dot(sub(pos[a], cen), cross(sub(pos[b], cen), sub(pos[c], cen))) for a, b, c in tris)
    return tris if vol > 0 else [(a, c, b) for a, b, c in tris]


def bellows(p0, p1, radius, n_around, n_rings):
    """Open corrugated tube from p0 to p1: (positions, triangles, t along the tube per vertex)."""
    axis = sub(p1, p0)
    length = math.sqrt(dot(axis, axis))
    d = tuple(c / length for c in axis)
    helper = (0.0, 0.0, 1.0) if abs(d[2]) < 0.9 else (1.0, 0.0, 0.0)
    u = cross(d, helper)
    ul = math.sqrt(dot(u, u))
    u = tuple(c / ul for c in u)
    v = cross(d, u)
    pos, ts = [], []
    for r in range(n_rings + 1):
        t = r / n_rings
        rad = radius * (1.0 + 0.12 * math.cos(2.0 * math.pi * 6.0 * t))  # six ridges
        c = add(p0, tuple(x * length * t for x in d))
        for i in range(n_around):
            th = 2.0 * math.pi * i / n_around
            off = tuple(rad * (math.cos(th) * u[k] + math.sin(th) * v[k]) for k in range(3))
            pos.append(add(c, off))
            ts.append(t)
    tris = []
    for r in range(n_rings):
        for i in range(n_around):
            a, b = r * n_around + i, r * n_around + (i + 1) % n_around
            c, e = b + n_around, a + n_around
            tris += [(a, b, c), (a, c, e)]
    # Outward: the normal of the first triangle points away from the axis.
    a, b, c = tris[0]
    n = cross(sub(pos[b], pos[a]), sub(pos[c], pos[a]))
    if dot(n, sub(pos[a], p0)) < 0:
        tris = [(a, c, b) for a, b, c in tris]
    return pos, tris, ts


def normals(pos, tris):
    acc = [(0.0, 0.0, 0.0)] * len(pos)
    for a, b, c in tris:
        n = cross(sub(pos[b], pos[a]), sub(pos[c], pos[a]))
        for i in (a, b, c):
            acc[i] = add(acc[i], n)
    out = []
    for n in acc:
        l = math.sqrt(dot(n, n)) or 1.0
        out.append((n[0] / l, n[1] / l, n[2] / l))
    return out


def primitive(b, pos, tris, material, skin=None):
    """A triangle primitive over new accessors (POSITION, NORMAL, JOINTS_0/WEIGHTS_0 when `skin` is
    (joints, weights), then the indices, in that order)."""
    attributes = {'POSITION': b.accessor('f', FLOAT, 'VEC3', pos, 34962, minmax=True),
                  'NORMAL': b.accessor('f', FLOAT, 'VEC3', normals(pos, tris), 34962)}
    if skin:
        attributes['JOINTS_0'] = b.accessor('B', UBYTE, 'VEC4', skin[0], 34962)
        attributes['WEIGHTS_0'] = b.accessor('f', FLOAT, 'VEC4', skin[1], 34962)
    return {'attributes': attributes, 'indices': b.accessor('H', USHORT, 'SCALAR', [i for t in tris for i in t], 34963),
            'material': material, 'mode': 4}


def walk_keys(times):
    """Per joint name: rotation keys (x, y, z, w) over `times` (a 2 s walk cycle)."""
    def rot(axis, deg):
        return quat_axis_angle(axis, math.radians(deg))

    keys = {}
    for side, ph in (('l', 0.0), ('r', math.pi)):
        s = [math.sin(math.pi * t + ph) for t in times]
        keys['shoulder_' + side] = [rot((0.0, 0.0, 1.0), (1 if side == 'l' else -1) * (-30.0 + 25.0 * x)) for x in s]
        keys['elbow_' + side] = [rot((0.0, 1.0, 0.0), (-1 if side == 'l' else 1) * (35.0 + 35.0 * x)) for x in s]
        keys['hip_' + side] = [rot((1.0, 0.0, 0.0), -25.0 * x) for x in s]
        keys['knee_' + side] = [rot((1.0, 0.0, 0.0), 30.0 + 30.0 * x) for x in s]
    keys['head'] = [rot((0.0, 1.0, 0.0), 20.0 * math.sin(math.pi * t)) for t in times]
    keys['spine'] = [rot((0.0, 1.0, 0.0), 8.0 * math.sin(math.pi * t)) for t in times]
    return keys


def patch(centre, half_u, half_v, n_u, n_v, normal_axis):
    """Flat open grid of (n_u x n_v) quads facing +normal_axis: (positions, triangles)."""
    others = [a for a in range(3) if a != normal_axis]
    pos = []
    for j in range(n_v + 1):
        for i in range(n_u + 1):
            v = list(centre)
            v[others[0]] += half_u * (2.0 * i / n_u - 1.0)
            v[others[1]] += half_v * (2.0 * j / n_v - 1.0)
            pos.append(tuple(v))
    tris = []
    for j in range(n_v):
        for i in range(n_u):
            a, b = j * (n_u + 1) + i, j * (n_u + 1) + i + 1
            c, d = a + n_u + 1, b + n_u + 1
            tris += [(a, b, d), (a, d, c)]
    n = cross(sub(pos[tris[0][1]], pos[tris[0][0]]), sub(pos[tris[0][2]], pos[tris[0][0]]))
    if n[normal_axis] < 0:
        tris = [(a, c, b) for a, b, c in tris]
    return pos, tris


# Small parts (--extras): name, joint, material, centre (m), half extents (m) in the patch plane,
# quads along each, facing +z.
SMALL_PARTS = [
    ('eye_l', 'head', BLACK, (0.04, 1.77, 0.112), (0.018, 0.012), (2, 2)),
    ('eye_r', 'head', BLACK, (-0.04, 1.77, 0.112), (0.018, 0.012), (2, 2)),
    ('visor_slit', 'head', BLACK, (0.0, 1.72, 0.113), (0.06, 0.004), (1, 1)),
]


def main(out_path, extras=False):
    b = Bin()
    S = ROOT_SCALE
    nodes = [{'name': 'Robot', 'scale': [S, S, S], 'children': [1]}]
    for name, parent, p in JOINTS:
        base = (0.0, 0.0, 0.0) if parent is None else JOINTS[JOINT_INDEX[parent]][2]
        nodes.append({'name': name, 'translation': [(p[k] - base[k]) / S for k in range(3)]})
    for j, (name, parent, _) in enumerate(JOINTS):
        if parent is not None:
            nodes[1 + JOINT_INDEX[parent]].setdefault('children', []).append(1 + j)

    meshes, triangles = [], 0
    # Rigid parts: mesh in the joint's units (1/100 of the world), centred on the part node.
    for name, joint, material, centre, half, axis, exps, na, nr in PARTS:
        pos, tris = superellipsoid((0.0, 0.0, 0.0), tuple(h / S for h in half), axis, exps, na, nr)
        prim = primitive(b, pos, tris, material)
        mesh = {'name': name, 'primitives': [prim]}
        if extras and name == 'helmet':
            # "open": the front half of the helmet pushed forward (a jaw or visor opening).
            deltas = [(0.0, 0.0, 0.3 * half[2] / S * max(0.0, p[2] / (half[2] / S)) ** 2) for p in pos]
            prim['targets'] = [{'POSITION': b.accessor('f', FLOAT, 'VEC3', deltas, 34962, minmax=True)}]
            mesh['weights'] = [0.0]
            mesh['extras'] = {'targetNames': ['open']}
            morph_node = len(nodes)
        meshes.append(mesh)
        triangles += len(tris)
        jp = JOINTS[JOINT_INDEX[joint]][2]
        nodes.append({'name': name, 'mesh': len(meshes) - 1, 'translation': [(centre[k] - jp[k]) / S for k in range(3)]})
        nodes[1 + JOINT_INDEX[joint]].setdefault('children', []).append(len(nodes) - 1)

    if extras:
        for name, joint, material, centre, half, quads in SMALL_PARTS:
            jp = JOINTS[JOINT_INDEX[joint]][2]
            pos, tris = patch(tuple((centre[k] - jp[k]) / S for k in range(3)), half[0] / S, half[1] / S,
                              quads[0], quads[1], 2)
            meshes.append({'name': name, 'primitives': [primitive(b, pos, tris, material)]})
            triangles += len(tris)
            nodes.append({'name': name, 'mesh': len(meshes) - 1})
            nodes[1 + JOINT_INDEX[joint]].setdefault('children', []).append(len(nodes) - 1)

    # Inverse bind matrices: the inverse of each joint's world matrix at rest, S(100) T(p / 100).
    ibms = []
    for _, _, p in JOINTS:
        m = [0.0] * 16
        for k in range(3):
            m[k * 5] = 1.0 / S
            m[12 + k] = -p[k] / S
        m[15] = 1.0
        ibms.append(m)
    a_ibm = b.accessor('f', FLOAT, 'MAT4', ibms)

    skins, skinned_nodes = [], []
    for name, upper, lower, p0, p1, radius, na, nr in BELLOWS:
        pos, tris, ts = bellows(p0, p1, radius, na, nr)
        ju, jl = JOINT_INDEX[upper], JOINT_INDEX[lower]
        joints, weights = [], []
        for t in ts:
            w = smoothstep(0.3, 0.7, t)
            # Unused slots hold joint 0 with weight 0 (the validator warns about a used joint there).
            if w <= 0.0 or w >= 1.0:
                joints.append((ju if w <= 0.0 else jl, 0, 0, 0))
                weights.append((1.0, 0.0, 0.0, 0.0))
            else:
                joints.append((ju, jl, 0, 0))
                weights.append((1.0 - w, w, 0.0, 0.0))
        meshes.append({'name': name, 'primitives': [primitive(b, pos, tris, BLACK, (joints, weights))]})
        triangles += len(tris)
        skins.append({'name': name, 'inverseBindMatrices': a_ibm, 'skeleton': 1,
                      'joints': [1 + j for j in range(len(JOINTS))]})
        # The skinned mesh node sits at the scene root: its own transform is ignored when skinned.
        nodes.append({'name': name, 'mesh': len(meshes) - 1, 'skin': len(skins) - 1})
        skinned_nodes.append(len(nodes) - 1)

    if extras:
        # Gloves: authored in 1/100 of the world like the rigid parts; J = G(joint) IBM must keep the
        # x100, so IBM = T(-p / 100) (G = S(100) T(p / 100)). Their nodes hang from the wrists with a
        # x100 scale of their own, which glTF ignores for a skinned mesh.
        ibms_glove = []
        for _, _, p in JOINTS:
            m = [0.0] * 16
            for k in range(3):
                m[k * 5] = 1.0
                m[12 + k] = -p[k] / S
            m[15] = 1.0
            ibms_glove.append(m)
        a_ibm_glove = b.accessor('f', FLOAT, 'MAT4', ibms_glove)
        for side, sx in (('l', 1.0), ('r', -1.0)):
            name = 'glove_' + side
            centre = (0.86 * sx, 1.48, 0.0)
            pos, tris = superellipsoid(tuple(c / S for c in centre), (0.045 / S, 0.03 / S, 0.045 / S), 0, (0.8, 0.8), 10, 6)
            wrist, elbow = JOINT_INDEX['wrist_' + side], JOINT_INDEX['elbow_' + side]
            joints, weights = [], []
            for p in pos:
                w = smoothstep(0.0, 1.0, (abs(p[0] * S) - 0.815) / 0.03)  # the cuff follows the forearm
                if w <= 0.0 or w >= 1.0:  # one influence: unused slots hold joint 0 with weight 0
                    joints.append((wrist if w >= 1.0 else elbow, 0, 0, 0))
                    weights.append((1.0, 0.0, 0.0, 0.0))
                else:
                    joints.append((wrist, elbow, 0, 0))
                    weights.append((w, 1.0 - w, 0.0, 0.0))
            meshes.append({'name': name, 'primitives': [primitive(b, pos, tris, GREY, (joints, weights))]})
            triangles += len(tris)
            skins.append({'name': name, 'inverseBindMatrices': a_ibm_glove, 'skeleton': 1,
                          'joints': [1 + j for j in range(len(JOINTS))]})
            nodes.append({'name': name, 'mesh': len(meshes) - 1, 'skin': len(skins) - 1, 'scale': [S, S, S]})
            nodes[1 + wrist].setdefault('children', []).append(len(nodes) - 1)

    times = [0.25 * i for i in range(9)]
    a_time = b.accessor('f', FLOAT, 'SCALAR', times, minmax=True)
    samplers, channels = [], []
    for joint, keys in sorted(walk_keys(times).items()):
        samplers.append({'input': a_time, 'output': b.accessor('f', FLOAT, 'VEC4', keys), 'interpolation': 'LINEAR'})
        channels.append({'sampler': len(samplers) - 1, 'target': {'node': 1 + JOINT_INDEX[joint], 'path': 'rotation'}})
    if extras:
        opening = [0.5 - 0.5 * math.cos(math.pi * t) for t in times]
        samplers.append({'input': a_time, 'output': b.accessor('f', FLOAT, 'SCALAR', opening), 'interpolation': 'LINEAR'})
        channels.append({'sampler': len(samplers) - 1, 'target': {'node': morph_node, 'path': 'weights'}})

    def material(name, rgb, metal, rough):
        return {'name': name, 'pbrMetallicRoughness': {'baseColorFactor': list(rgb) + [1.0], 'metallicFactor': metal,
                                                       'roughnessFactor': rough}}

    gltf = {
        'asset': {'version': '2.0', 'generator': 'skelpm scripts/make_robot.py'},
        'scene': 0,
        'scenes': [{'name': 'Robot', 'nodes': [0] + skinned_nodes}],
        'nodes': nodes,
        'meshes': meshes,
        'skins': skins,
        'materials': [material('Orange', (0.9, 0.42, 0.08), 0.1, 0.5), material('Grey', (0.5, 0.52, 0.55), 0.8, 0.35),
                      material('Black', (0.04, 0.04, 0.04), 0.0, 0.8)],
        'animations': [{'name': 'walk', 'channels': channels, 'samplers': samplers}],
        'accessors': b.accessors,
        'bufferViews': b.views,
        'buffers': [{'byteLength': len(b.data)}],
    }
    size = write_glb(out_path, gltf, b.data)
    rigid = len(PARTS) + (len(SMALL_PARTS) if extras else 0)
    print('%s: %d triangles, %d meshes (%d rigid, %d skinned), %d joints, %d bytes' % (
        out_path, triangles, len(meshes), rigid, len(skins), len(JOINTS), size))


if __name__ == '__main__':
    args = sys.argv[1:]
    extras = '--extras' in args
    args = [a for a in args if a != '--extras']
    if len(args) != 1:
        sys.exit('usage: make_robot.py [--extras] OUT.glb')
    main(args[0], extras)
