// After material.glsl (the renderer puts the #version line and it first).
in vec3 v_view_pos;
in vec3 v_normal;
in float v_heat;
in vec2 v_uv;
in vec3 v_tangent, v_bitangent;

// 0 shaded (vertex normals), 1 facets (normals from screen derivatives: needs no normals),
// 2 silhouette (u_color), 3 per-face value (colour by vanishing level, highlights), 4 heat map,
// 5 flat u_color (wireframe overlay, lines), 6 the glTF material (material.glsl), 7 the
// collapse highlight overlay (faces valued 2 magenta, 3 cyan, others discarded; pulsing, alpha
// scaled by u_color.a), 8 its outline (the same colours, opaque)
uniform int u_mode;
uniform float u_pulse;  // 0..1, the highlight's pulse
uniform vec4 u_color;
uniform samplerBuffer u_face_value;  // per face slot: -1 base face, [0, 1] split / count, 2 and 3 highlights
uniform int u_face_begin;            // slot of the draw's first face

out vec4 o_color;

vec3 ramp(float t) {  // blue - cyan - green - yellow - red
  t = clamp(t, 0.0, 1.0);
  return clamp(vec3(1.5 - abs(4.0 * t - 3.0), 1.5 - abs(4.0 * t - 2.0), 1.5 - abs(4.0 * t - 1.0)), 0.0, 1.0);
}

// The next collapse's faces: removed (2) magenta, moved (3) cyan: neither hue is a material's usual one.
vec3 highlight_colour(float v) { return v > 2.5 ? vec3(0.0, 1.0, 1.0) : vec3(1.0, 0.0, 1.0); }

float light(vec3 n) {
  n = normalize(n);
  if (!gl_FrontFacing) n = -n;
  vec3 l = normalize(vec3(0.4, 0.7, 0.6));
  return 0.25 + 0.75 * max(dot(n, l), 0.0);
}

void main() {
  if (u_mode == 7 || u_mode == 8) {  // collapse highlight overlay: only the marked faces
    float v = texelFetch(u_face_value, u_face_begin + gl_PrimitiveID).r;
    if (v < 1.5) discard;
    vec3 c = highlight_colour(v);
    o_color = u_mode == 8 ? vec4(c, 1.0) : vec4(c, mix(0.45, 0.9, u_pulse) * u_color.a);
    return;
  }
  if (u_mode == 2 || u_mode == 5) {
    o_color = u_color;
    return;
  }
  vec3 facet = cross(dFdx(v_view_pos), dFdy(v_view_pos));
  if (u_mode == 6) {
    vec3 n = normalize(dot(v_normal, v_normal) > 0.0 ? v_normal : facet);
    float side = gl_FrontFacing ? 1.0 : -1.0;  // a back face flips its whole frame
    o_color = shade_material(side * n, side * v_tangent, side * v_bitangent, v_view_pos, v_uv);
    return;
  }
  if (u_mode == 1) {
    float s = light(facet);
    o_color = vec4(u_color.rgb * s, 1.0);
    return;
  }
  float s = light(dot(v_normal, v_normal) > 0.0 ? v_normal : facet);
  if (u_mode == 3) {
    float v = texelFetch(u_face_value, u_face_begin + gl_PrimitiveID).r;
    vec3 c = v < 0.0 ? vec3(0.55) : v > 1.5 ? highlight_colour(v) : ramp(v);
    o_color = vec4(c * s, 1.0);
  } else if (u_mode == 4) {
    o_color = vec4(ramp(v_heat) * s, 1.0);
  } else {
    o_color = vec4(u_color.rgb * s, 1.0);
  }
}
