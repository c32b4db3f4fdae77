#!/usr/bin/env python3
"""Generate skelpm's embedded default asset: a skinned, animated hand as glTF 2.0 binary (.glb).

Usage: python3 scripts/make_hand.py assets/hand.glb

Python 3 standard library only; the output is deterministic (same bytes on every run).

Model (metres, +Y from wrist to fingertips, palm faces +Z, thumb on +X):
  * a palm/wrist tube with a superellipse cross-section, open at the wrist cuff (a border) and closed by a
    dome at the knuckles;
  * five tapered, closed capsules (thumb, index, middle, ring, little) that start inside the palm;
  * every tube's u wraps around it, so each has a UV seam (duplicated positions with u = 0 and u = 1);
  * 17 joints: wrist (skeleton root) -> palm -> 3 joints per finger; smooth weights (at most 3 influences,
    sorted descending, summing to 1 in float32) that blend adjacent joints across each knuckle;
  * a morph target "fist" (POSITION and NORMAL deltas): the flesh of a clenched hand, along the normal: thenar
    and hypothenar bulge, the palm hollows, the knuckles ridge on the back, the finger pads swell;
  * animations "curl" (fist and back, 2 s) and "spread" (fingers apart and back, 2 s), LINEAR rotations, and
    "clench" (fingers half curled with the "fist" weight 0 -> 1 -> 0, 2 s: a corrective shape driven with the
    joints).
"""
import json
import math
import struct
import sys

# ----------------------------------------------------------------------------------------------- small math


def add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def scale(a, s):
    return (a[0] * s, a[1] * s, a[2] * s)


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def norm(a):
    l = math.sqrt(dot(a, a))
    return (a[0] / l, a[1] / l, a[2] / l)


def lerp(a, b, t):
    return a + (b - a) * t


def smoothstep(e0, e1, x):
    t = min(1.0, max(0.0, (x - e0) / (e1 - e0)))
    return t * t * (3.0 - 2.0 * t)


def mat_apply(R, v):
    """R is a 3x3 matrix given by its columns (c0, c1, c2)."""
    return add(add(scale(R[0], v[0]), scale(R[1], v[1])), scale(R[2], v[2]))


def quat_from_cols(R):
    """Unit quaternion (x, y, z, w) of the rotation whose matrix has columns R."""
    m00, m10, m20 = R[0]
    m01, m11, m21 = R[1]
    m02, m12, m22 = R[2]
    tr = m00 + m11 + m22
    if tr > 0.0:
        s = math.sqrt(tr + 1.0) * 2.0
        q = ((m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s, 0.25 * s)
    elif m00 > m11 and m00 > m22:
        s = math.sqrt(1.0 + m00 - m11 - m22) * 2.0
        q = (0.25 * s, (m01 + m10) / s, (m02 + m20) / s, (m21 - m12) / s)
    elif m11 > m22:
        s = math.sqrt(1.0 + m11 - m00 - m22) * 2.0
        q = ((m01 + m10) / s, 0.25 * s, (m12 + m21) / s, (m02 - m20) / s)
    else:
        s = math.sqrt(1.0 + m22 - m00 - m11) * 2.0
        q = ((m02 + m20) / s, (m12 + m21) / s, 0.25 * s, (m10 - m01) / s)
    return quat_normalize(q)


def quat_axis_angle(axis, angle):
    axis = norm(axis)
    s = math.sin(angle * 0.5)
    return (axis[0] * s, axis[1] * s, axis[2] * s, math.cos(angle * 0.5))


def quat_mul(a, b):
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz)


def quat_normalize(q):
    l = math.sqrt(sum(c * c for c in q))
    q = tuple(c / l for c in q)
    return q if q[3] >= 0.0 else tuple(-c for c in q)


def f32(x):
    return struct.unpack('<f', struct.pack('<f', x))[0]


# ----------------------------------------------------------------------------------------------- skeleton
#
# Every finger: knuckle position K (the proximal joint, inside the palm), bind direction d, bending direction
# n (flexion moves d towards n), segment lengths, base and tip radius. The finger's frame R has columns
# (a, d, z) with a = d x n the flexion axis, z = a x d (~ n): joints' local +Y runs along the finger.

PALM_JOINT_POS = (0.0, 0.012, 0.0)
N_PALM = (0.0, 0.0, 1.0)


def finger(name, knuckle, splay_deg, lengths, r0, r1, curl_deg, spread_deg, out_dir, bend=N_PALM, direction=None):
    if direction is None:
        s = math.radians(splay_deg)
        direction = (math.sin(s), math.cos(s), 0.0)
    d = norm(direction)
    a = norm(cross(d, bend))
    z = cross(a, d)
    return dict(name=name, K=knuckle, d=d, R=(a, d, z), L=lengths, r0=r0, r1=r1, curl=curl_deg,
                spread=spread_deg, out=out_dir)


FINGERS = [
    finger('thumb', (0.020, 0.018, 0.004), 0, (0.042, 0.031, 0.025), 0.0112, 0.0084,
           (28.0, 38.0, 55.0), 14.0, (1.0, -0.35, 0.0), bend=norm((-0.55, 0.15, 0.82)),
           direction=(0.60, 0.74, 0.30)),
    finger('index', (0.0255, 0.086, 0.0), 5.0, (0.040, 0.025, 0.020), 0.0085, 0.0068,
           (80.0, 95.0, 60.0), 12.0, (1.0, 0.0, 0.0)),
    finger('middle', (0.0085, 0.089, 0.0), 1.0, (0.045, 0.028, 0.022), 0.0090, 0.0072,
           (82.0, 98.0, 62.0), 2.0, (1.0, 0.0, 0.0)),
    finger('ring', (-0.0095, 0.087, 0.0), -3.0, (0.042, 0.027, 0.021), 0.0085, 0.0068,
           (84.0, 98.0, 62.0), 8.0, (-1.0, 0.0, 0.0)),
    finger('little', (-0.0265, 0.081, 0.0), -9.0, (0.032, 0.020, 0.018), 0.0073, 0.0058,
           (86.0, 96.0, 60.0), 17.0, (-1.0, 0.0, 0.0)),
]

# Joint indices (order of skin.joints): 0 wrist, 1 palm, 2 + 3*f + k for finger f, joint k in 0..2.
J_WRIST, J_PALM = 0, 1


def jfinger(f, k):
    return 2 + 3 * f + k


NUM_JOINTS = 2 + 3 * len(FINGERS)

# ----------------------------------------------------------------------------------------------- geometry

PALM_SEGS, PALM_RINGS = 40, 26          # 2*40*25 + 40 = 2040 triangles (open cuff, dome pole)
FINGER_SEGS = 12                        # per finger: 2*12*28 + 2*12 = 696 triangles
BASE_CAP_RINGS, TIP_CAP_RINGS, SHAFT_RINGS = 3, 4, 22

Y_CUFF, Y_DOME, DOME_H = -0.030, 0.084, 0.015


def palm_section(y):
    """Half width, half thickness and superellipse exponent of the palm at height y (below the dome)."""
    t = smoothstep(Y_CUFF, 0.018, y)
    u = smoothstep(0.018, Y_DOME, y)
    a = lerp(lerp(0.029, 0.0405, t), 0.0435, u)
    b = lerp(lerp(0.0195, 0.0150, t), 0.0135, u)
    n = lerp(2.2, 3.0, t)
    return a, b, n


def spow(c, e):
    return math.copysign(abs(c) ** e, c)


def palm_point(theta, a, b, n):
    c, s = math.cos(theta), math.sin(theta)
    return a * spow(c, 2.0 / n), b * spow(s, 2.0 / n)


class Builder:
    def __init__(self):
        self.pos, self.uv, self.wts, self.tris, self.components = [], [], [], [], []

    def tube(self, rings, start_pole, end_pole, rect, weight_fn):
        """rings: list of (v, [M points]) along the tube; poles: (v, point) or None. rect: (u0, v0, du, dv)
        of the tube's UV chart. Each ring gets M+1 vertices (the last repeats the first position with u=1:
        the UV seam)."""
        u0, v0, du, dv = rect
        first = len(self.pos)
        m = len(rings[0][1])

        def vert(p, u, v):
            self.pos.append(p)
            self.uv.append((u0 + du * u, v0 + dv * v))
            self.wts.append(weight_fn(p))
            return len(self.pos) - 1

        ids = []
        for v, pts in rings:
            row = [vert(pts[j % m], j / m, v) for j in range(m + 1)]
            ids.append(row)
        for i in range(len(ids) - 1):
            for j in range(m):
                a, b, c, d = ids[i][j], ids[i + 1][j], ids[i][j + 1], ids[i + 1][j + 1]
                self.tris.append((a, b, c))
                self.tris.append((c, b, d))
        if start_pole is not None:
            p = vert(start_pole[1], 0.5, start_pole[0])
            for j in range(m):
                self.tris.append((p, ids[0][j], ids[0][j + 1]))
        if end_pole is not None:
            p = vert(end_pole[1], 0.5, end_pole[0])
            for j in range(m):
                self.tris.append((ids[-1][j], p, ids[-1][j + 1]))
        self.components.append((first, len(self.pos)))


def palm_weights(p):
    x, y, z = p
    w = {}
    wrist = 1.0 - smoothstep(-0.016, 0.010, y)
    rest = 1.0 - wrist
    inf = {}
    # Palm skin near each knuckle follows that finger's proximal joint a little.
    for f, fg in enumerate(FINGERS[1:], start=1):
        kx, ky = fg['K'][0], fg['K'][1]
        g = math.exp(-((x - kx) / 0.0095) ** 2) * smoothstep(ky - 0.020, ky + 0.004, y)
        inf[jfinger(f, 0)] = 0.38 * g
    # Thenar region follows the thumb's first joint.
    th = FINGERS[0]
    a = th['K']
    b = add(a, scale(th['d'], th['L'][0]))
    ab = sub(b, a)
    t = max(0.0, min(1.0, dot(sub(p, a), ab) / dot(ab, ab)))
    dist = math.sqrt(dot(sub(p, add(a, scale(ab, t))), sub(p, add(a, scale(ab, t)))))
    inf[jfinger(0, 0)] = 0.5 * (1.0 - smoothstep(0.011, 0.030, dist))
    total = sum(inf.values())
    if total > 0.9:
        inf = {k: v * 0.9 / total for k, v in inf.items()}
        total = 0.9
    w[J_WRIST] = wrist
    w[J_PALM] = rest * (1.0 - total)
    for k, v in inf.items():
        w[k] = rest * v
    return w


def build_palm(bld):
    rings = []
    n_shaft = PALM_RINGS - 8
    for i in range(n_shaft):
        y = lerp(Y_CUFF, Y_DOME, i / (n_shaft - 1))
        a, b, n = palm_section(y)
        pts = []
        for j in range(PALM_SEGS):
            px, pz = palm_point(2.0 * math.pi * j / PALM_SEGS, a, b, n)
            pts.append((px, y, pz))
        rings.append((i / (n_shaft - 1) * 0.8, pts))
    a, b, n = palm_section(Y_DOME)
    for k in range(1, 9):
        al = k / 9 * (math.pi / 2)
        y = Y_DOME + DOME_H * math.sin(al)
        c = math.cos(al) ** 0.8
        pts = []
        for j in range(PALM_SEGS):
            px, pz = palm_point(2.0 * math.pi * j / PALM_SEGS, a * c, b * c, n)
            pts.append((px, y, pz))
        rings.append((0.8 + 0.2 * k / 9, pts))
    bld.tube(rings, None, (1.0, (0.0, Y_DOME + DOME_H, 0.0)), (0.0, 0.0, 1.0, 0.4), palm_weights)


def finger_radius(fg, s, s_end):
    L1, L2, _ = fg['L']
    r = lerp(fg['r0'], fg['r1'], max(0.0, min(1.0, s / s_end)))
    for sj in (L1, L1 + L2):
        r *= 1.0 + 0.05 * math.exp(-((s - sj) / 0.004) ** 2)
    return r


def finger_weight_fn(f, fg):
    L1, L2, _ = fg['L']
    K, d = fg['K'], fg['d']
    bones = [J_PALM, jfinger(f, 0), jfinger(f, 1), jfinger(f, 2)]
    bounds = [(0.0, 0.75 * fg['r0']), (L1, 0.0065), (L1 + L2, 0.0055)]

    def fn(p):
        s = dot(sub(p, K), d)
        w = {}
        acc = 1.0
        for i, (b, h) in enumerate(bounds):
            t = smoothstep(b - h, b + h, s)
            w[bones[i]] = acc * (1.0 - t)
            acc *= t
        w[bones[3]] = acc
        return w
    return fn


def build_finger(bld, f, fg):
    K, R = fg['K'], fg['R']
    s_end = sum(fg['L']) - fg['r1']          # centre of the tip hemisphere
    zs = 0.88                               # fingers are a little flatter than wide
    m = FINGER_SEGS

    def ring(s, r):
        pts = []
        for j in range(m):
            th = 2.0 * math.pi * j / m
            pts.append(add(K, mat_apply(R, (r * math.cos(th), s, zs * r * math.sin(th)))))
        return pts

    total_len = s_end + fg['r0'] + fg['r1']

    def vcoord(s):
        return (s + fg['r0']) / total_len

    rings = []
    r0 = finger_radius(fg, 0.0, s_end)
    for k in range(1, BASE_CAP_RINGS + 1):
        al = k / (BASE_CAP_RINGS + 1) * (math.pi / 2)
        s = -r0 * math.cos(al)
        rings.append((vcoord(s), ring(s, r0 * math.sin(al))))
    for i in range(SHAFT_RINGS):
        s = s_end * i / (SHAFT_RINGS - 1)
        rings.append((vcoord(s), ring(s, finger_radius(fg, s, s_end))))
    r1 = finger_radius(fg, s_end, s_end)
    for k in range(1, TIP_CAP_RINGS + 1):
        al = k / (TIP_CAP_RINGS + 1) * (math.pi / 2)
        s = s_end + r1 * math.sin(al)
        rings.append((vcoord(s), ring(s, r1 * math.cos(al))))
    base_pole = (0.0, add(K, mat_apply(R, (0.0, -r0, 0.0))))
    tip_pole = (1.0, add(K, mat_apply(R, (0.0, s_end + r1, 0.0))))
    bld.tube(rings, base_pole, tip_pole, (0.2 * f, 0.4, 0.2, 0.6), finger_weight_fn(f, fg))


def vertex_normals(bld, keys=None):
    """Area-weighted face normals, shared by all wedges at one position (of `keys`, default the positions) of
    one component (smooth across the UV seam)."""
    comp = [0] * len(bld.pos)
    for c, (a, b) in enumerate(bld.components):
        for i in range(a, b):
            comp[i] = c
    keys = bld.pos if keys is None else keys
    key = [(comp[i], keys[i]) for i in range(len(bld.pos))]
    acc = {}
    for t in bld.tris:
        p0, p1, p2 = (bld.pos[i] for i in t)
        n = cross(sub(p1, p0), sub(p2, p0))
        for i in t:
            k = key[i]
            acc[k] = add(acc.get(k, (0.0, 0.0, 0.0)), n)
    return [norm(acc[key[i]]) for i in range(len(bld.pos))]


def pack_weights(w):
    """At most 3 influences, weights sorted descending, float32 sum exactly 1 (within 1e-7)."""
    items = sorted(((v, j) for j, v in w.items() if v > 0.004), key=lambda e: (-e[0], e[1]))[:3]
    tot = sum(v for v, _ in items)
    items = [(v / tot, j) for v, j in items]
    ws = [f32(v) for v, _ in items]
    ws[0] = f32(1.0 - sum(ws[1:]))
    s32 = 0.0
    for v in ws:
        s32 = f32(s32 + v)
    assert abs(sum(ws) - 1.0) <= 1e-7 and abs(s32 - 1.0) <= 1e-7, (ws, sum(ws))
    assert all(ws[i] >= ws[i + 1] for i in range(len(ws) - 1)), ws
    joints = [j for _, j in items]
    while len(ws) < 4:
        ws.append(0.0)
        joints.append(0)
    return joints, ws


# ----------------------------------------------------------------------------------------------- morph target


def bump(p, centre, radius):
    d = sub(p, centre)
    return math.exp(-dot(d, d) / (radius * radius))


def fist_offset(comp, p, n):
    """Signed distance (metres) the "fist" target moves a vertex of component `comp` (0 palm, 1 + f finger f)
    at position p with normal n, along n. Smooth in p and n, so wedges at one position move alike."""
    front = smoothstep(0.1, 0.6, n[2])       # palm side
    back = smoothstep(0.1, 0.6, -n[2])
    if comp == 0:
        m = front * (0.0035 * bump(p, (0.019, 0.020, 0.012), 0.013)       # thenar eminence
                     + 0.0025 * bump(p, (-0.030, 0.030, 0.012), 0.011)    # hypothenar eminence
                     - 0.0022 * bump(p, (-0.002, 0.050, 0.014), 0.014))   # the palm hollows
        for fg in FINGERS[1:]:                                           # knuckle ridges
            m += 0.0020 * back * bump(p, (fg['K'][0], fg['K'][1] + 0.004, -0.012), 0.0065)
        return m
    fg = FINGERS[comp - 1]
    s = dot(sub(p, fg['K']), fg['d']) / sum(fg['L'])                   # 0 at the knuckle, ~1 at the tip
    pad = max(0.0, dot(n, fg['R'][2]))                                   # flexion side of the finger
    return 0.0012 * pad * smoothstep(0.55, 0.8, s) * (1.0 - smoothstep(0.92, 1.0, s))


def fist_target(bld, normals):
    """POSITION and NORMAL deltas of the "fist" target (float32-rounded)."""
    comp = [0] * len(bld.pos)
    for c, (a, b) in enumerate(bld.components):
        for i in range(a, b):
            comp[i] = c
    moved = Builder()
    moved.tris, moved.components = bld.tris, bld.components
    dpos = []
    for i, (p, n) in enumerate(zip(bld.pos, normals)):
        d = scale(n, fist_offset(comp[i], p, n))
        dpos.append(d)
        moved.pos.append(add(p, d))
    # Normals keyed by the unmoved position, so wedges sharing one stay shared.
    moved_normals = vertex_normals(moved, keys=bld.pos)
    dnrm = [tuple(f32(c) for c in sub(m, n)) for m, n in zip(moved_normals, normals)]
    return [tuple(f32(c) for c in d) for d in dpos], dnrm


# ----------------------------------------------------------------------------------------------- animation

FPS, DURATION = 20, 2.0
TIMES = [k / FPS for k in range(int(DURATION * FPS) + 1)]     # 41 keys


def envelope(t):
    """0 -> 1 -> 0 over the clip, smooth at the ends and at the turn."""
    return 0.5 - 0.5 * math.cos(2.0 * math.pi * t / DURATION)


def curl_channels(bind_rot, amount):
    """Rotation channels bending every finger joint by `amount` of its full curl, in and out."""
    channels = []
    for f, fg in enumerate(FINGERS):
        for k in range(3):
            node = jfinger(f, k)
            ang = math.radians(fg['curl'][k]) * amount
            keys = []
            for t in TIMES:
                q = quat_axis_angle((1.0, 0.0, 0.0), ang * envelope(t))   # about the local flexion axis
                keys.append(quat_normalize(quat_mul(bind_rot[node], q)))
            channels.append((2 + node, 'rotation', keys))
    return channels


def build_anims(bind_rot):
    """(name, [(node, path, keys)]) per clip; node indices of the glTF (joints start at 2, the mesh is 1)."""
    spread = []
    for f, fg in enumerate(FINGERS):
        node = jfinger(f, 0)
        axis = cross(fg['d'], fg['out'])                                   # world axis moving d towards out
        ang = math.radians(fg['spread'])
        keys = []
        for t in TIMES:
            q = quat_axis_angle(axis, ang * envelope(t))
            keys.append(quat_normalize(quat_mul(q, bind_rot[node])))
        spread.append((2 + node, 'rotation', keys))
    clench = curl_channels(bind_rot, 0.5) + [(1, 'weights', [f32(envelope(t)) for t in TIMES])]
    return [('curl', curl_channels(bind_rot, 1.0)), ('spread', spread), ('clench', clench)]


# ----------------------------------------------------------------------------------------------- glTF


class Bin:
    def __init__(self):
        self.data = bytearray()
        self.views, self.accessors = [], []

    def view(self, raw, target=None):
        while len(self.data) % 4:
            self.data.append(0)
        v = {'buffer': 0, 'byteOffset': len(self.data), 'byteLength': len(raw)}
        if target is not None:
            v['target'] = target
        self.data.extend(raw)
        self.views.append(v)
        return len(self.views) - 1

    def accessor(self, fmt, comp_type, type_, rows, target=None, minmax=False, normalized=False):
        ncomp = {'SCALAR': 1, 'VEC2': 2, 'VEC3': 3, 'VEC4': 4, 'MAT4': 16}[type_]
        flat = [c for r in rows for c in (r if ncomp > 1 else (r,))]
        raw = struct.pack('<%d%s' % (len(flat), fmt), *flat)
        acc = {'bufferView': self.view(raw, target), 'componentType': comp_type, 'count': len(rows),
               'type': type_}
        if normalized:
            acc['normalized'] = True
        if minmax:
            back = struct.unpack('<%d%s' % (len(flat), fmt), raw)
            cols = [back[i::ncomp] for i in range(ncomp)]
            acc['min'] = [min(c) for c in cols]
            acc['max'] = [max(c) for c in cols]
        self.accessors.append(acc)
        return len(self.accessors) - 1


def write_glb(out_path, gltf, data):
    """Writes the GLB framing (JSON chunk, BIN chunk) of `gltf` and the bytes `data`; returns the size."""
    js = json.dumps(gltf, separators=(',', ':')).encode('utf-8')
    while len(js) % 4:
        js += b' '
    binc = bytes(data)
    while len(binc) % 4:
        binc += b'\0'
    total = 12 + 8 + len(js) + 8 + len(binc)
    out = struct.pack('<4sII', b'glTF', 2, total)
    out += struct.pack('<I4s', len(js), b'JSON') + js
    out += struct.pack('<I4s', len(binc), b'BIN\0') + binc
    with open(out_path, 'wb') as fh:
        fh.write(out)
    return len(out)


def main(out_path):
    bld = Builder()
    build_palm(bld)
    for f, fg in enumerate(FINGERS):
        build_finger(bld, f, fg)
    normals = vertex_normals(bld)
    fist_pos, fist_nrm = fist_target(bld, normals)
    packed = [pack_weights(w) for w in bld.wts]

    # Orientation check: every closed tube must enclose positive volume (outward winding).
    for a, b in bld.components:
        vol = 0.0
        for t in bld.tris:
            if a <= t[0] < b:
                p0, p1, p2 = (bld.pos[i] for i in t)
                vol += dot(p0, cross(p1, p2)) / 6.0
        assert vol > 0.0, 'inward winding'

    # Skeleton: world bind transforms (rotation columns, translation).
    world = [None] * NUM_JOINTS
    ident = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    world[J_WRIST] = (ident, (0.0, 0.0, 0.0))
    world[J_PALM] = (ident, PALM_JOINT_POS)
    local = {J_WRIST: (ident, (0.0, 0.0, 0.0)), J_PALM: (ident, PALM_JOINT_POS)}
    for f, fg in enumerate(FINGERS):
        R, K = fg['R'], fg['K']
        world[jfinger(f, 0)] = (R, K)
        local[jfinger(f, 0)] = (R, sub(K, PALM_JOINT_POS))
        p = K
        for k in (1, 2):
            p = add(p, scale(fg['d'], fg['L'][k - 1]))
            world[jfinger(f, k)] = (R, p)
            local[jfinger(f, k)] = (ident, (0.0, fg['L'][k - 1], 0.0))
    bind_rot = {j: quat_from_cols(local[j][0]) for j in range(NUM_JOINTS)}

    ibms = []
    for R, p in world:
        # inverse of [R p; 0 1] is [R^T, -R^T p]; glTF matrices are column-major.
        rt_p = (dot(R[0], p), dot(R[1], p), dot(R[2], p))
        m = [0.0] * 16
        for r in range(3):
            for c in range(3):
                m[c * 4 + r] = R[r][c]          # (R^T)[r][c] = R[c][r] = column r, row c
            m[12 + r] = -rt_p[r]
        m[15] = 1.0
        ibms.append(m)

    b = Bin()
    FLOAT, USHORT, UBYTE = 5126, 5123, 5121
    a_pos = b.accessor('f', FLOAT, 'VEC3', bld.pos, 34962, minmax=True)
    a_nrm = b.accessor('f', FLOAT, 'VEC3', normals, 34962)
    a_uv = b.accessor('f', FLOAT, 'VEC2', bld.uv, 34962)
    a_jnt = b.accessor('B', UBYTE, 'VEC4', [j for j, _ in packed], 34962)
    a_wgt = b.accessor('f', FLOAT, 'VEC4', [w for _, w in packed], 34962)
    a_fist_pos = b.accessor('f', FLOAT, 'VEC3', fist_pos, 34962, minmax=True)
    a_fist_nrm = b.accessor('f', FLOAT, 'VEC3', fist_nrm, 34962)
    a_idx = b.accessor('H', USHORT, 'SCALAR', [i for t in bld.tris for i in t], 34963)
    a_ibm = b.accessor('f', FLOAT, 'MAT4', ibms)
    a_time = b.accessor('f', FLOAT, 'SCALAR', TIMES, minmax=True)

    animations = []
    for name, channels in build_anims(bind_rot):
        samplers, chans = [], []
        for node, path, keys in channels:
            type_ = 'VEC4' if path == 'rotation' else 'SCALAR'
            samplers.append({'input': a_time, 'output': b.accessor('f', FLOAT, type_, keys),
                             'interpolation': 'LINEAR'})
            chans.append({'sampler': len(samplers) - 1, 'target': {'node': node, 'path': path}})
        animations.append({'name': name, 'channels': chans, 'samplers': samplers})

    joint_names = ['wrist', 'palm'] + ['%s_%d' % (fg['name'], k + 1) for fg in FINGERS for k in range(3)]
    children = {J_WRIST: [J_PALM], J_PALM: [jfinger(f, 0) for f in range(len(FINGERS))]}
    for f in range(len(FINGERS)):
        children[jfinger(f, 0)] = [jfinger(f, 1)]
        children[jfinger(f, 1)] = [jfinger(f, 2)]
    # The skinned mesh node sits at the scene root: its own transform is ignored when skinned.
    nodes = [{'name': 'HandRoot', 'children': [2]},
             {'name': 'HandMesh', 'mesh': 0, 'skin': 0}]
    for j in range(NUM_JOINTS):
        R, t = local[j]
        node = {'name': joint_names[j]}
        if j in children:
            node['children'] = [2 + c for c in children[j]]
        q = quat_from_cols(R)
        if q != (0.0, 0.0, 0.0, 1.0):
            node['rotation'] = list(q)
        if any(t):
            node['translation'] = list(t)
        nodes.append(node)

    gltf = {
        'asset': {'version': '2.0', 'generator': 'skelpm scripts/make_hand.py'},
        'scene': 0,
        'scenes': [{'name': 'Hand', 'nodes': [0, 1]}],
        'nodes': nodes,
        'meshes': [{'name': 'Hand', 'primitives': [{
            'attributes': {'POSITION': a_pos, 'NORMAL': a_nrm, 'TEXCOORD_0': a_uv, 'JOINTS_0': a_jnt,
                           'WEIGHTS_0': a_wgt},
            'targets': [{'POSITION': a_fist_pos, 'NORMAL': a_fist_nrm}],
            'indices': a_idx, 'material': 0, 'mode': 4}],
            'weights': [0.0], 'extras': {'targetNames': ['fist']}}],
        'skins': [{'name': 'HandSkin', 'inverseBindMatrices': a_ibm, 'skeleton': 2,
                   'joints': [2 + j for j in range(NUM_JOINTS)]}],
        'materials': [{'name': 'Skin', 'doubleSided': True, 'pbrMetallicRoughness': {
            'baseColorFactor': [0.86, 0.63, 0.52, 1.0], 'metallicFactor': 0.0, 'roughnessFactor': 0.6}}],
        'animations': animations,
        'accessors': b.accessors,
        'bufferViews': b.views,
        'buffers': [{'byteLength': len(b.data)}],
    }
    size = write_glb(out_path, gltf, b.data)
    print('%s: %d triangles, %d vertices, %d joints, clips %s, %d bytes' % (
        out_path, len(bld.tris), len(bld.pos), NUM_JOINTS, [a['name'] for a in animations], size))


if __name__ == '__main__':
    if len(sys.argv) != 2:
        sys.exit('usage: make_hand.py OUT.glb')
    main(sys.argv[1])
