#version 330 core
// Linear blend skinning with up to 16 influences (4 JOINTS_n/WEIGHTS_n sets; locations 8 to 11
// hold sets 2 and 3); the joint palette is a texture buffer of
// RGBA32F texels, 4 per joint (matrix columns), so any number of joints fits (>= 256 needed).
layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in uvec4 a_joints0;
layout(location = 3) in uvec4 a_joints1;
layout(location = 4) in vec4 a_weights0;
layout(location = 5) in vec4 a_weights1;
layout(location = 6) in vec2 a_uv;  // TEXCOORD_0 (0, 0 when absent)
layout(location = 7) in vec4 a_tangent;  // TANGENT (0 when absent)
layout(location = 8) in uvec4 a_joints2;
layout(location = 9) in uvec4 a_joints3;
layout(location = 10) in vec4 a_weights2;
layout(location = 11) in vec4 a_weights3;

uniform samplerBuffer u_palette;
uniform int u_skinned;     // 0: u_model alone
uniform mat4 u_model;      // applied after skinning
uniform mat4 u_view;
uniform mat4 u_proj;
uniform int u_heat_joint;  // joint whose weight is shown as a heat map, -1 for none
// Morph targets (applied before skinning, as glTF orders them): deltas in a texture buffer of
// RGBA32F texels (w unused), u_morph_slots per target (slot 0 POSITION, 1 NORMAL, 2 TANGENT), slot s of
// target k of vertex v at (k * u_morph_slots + s) * u_morph_stride + v; the up to 8 targets with a
// non-zero weight are listed with their weights.
uniform samplerBuffer u_morph;
uniform int u_morph_count;
uniform int u_morph_stride;
uniform int u_morph_slots;
uniform int u_morph_target[8];
uniform float u_morph_weight[8];

out vec3 v_view_pos;
out vec3 v_normal;
out float v_heat;
out vec2 v_uv;
out vec3 v_tangent, v_bitangent;  // view space; zero without a file tangent (the normal map then derives a frame)

mat4 joint_matrix(uint j) {
  int b = int(j) * 4;
  return mat4(texelFetch(u_palette, b), texelFetch(u_palette, b + 1), texelFetch(u_palette, b + 2),
              texelFetch(u_palette, b + 3));
}

// This vertex's weighted sum of the deltas in one slot (zero past the buffer's slots).
vec3 morph_delta(int slot) {
  vec3 d = vec3(0.0);
  if (slot >= u_morph_slots) return d;
  for (int k = 0; k < u_morph_count; ++k)
    d += u_morph_weight[k] *
         texelFetch(u_morph, (u_morph_target[k] * u_morph_slots + slot) * u_morph_stride + gl_VertexID).xyz;
  return d;
}

// One JOINTS_n/WEIGHTS_n set's share of the skinning matrix (and of the heat map's weight).
void add_influences(uvec4 j, vec4 w, inout mat4 skin) {
  for (int k = 0; k < 4; ++k) {
    if (w[k] != 0.0) skin += w[k] * joint_matrix(j[k]);
    if (int(j[k]) == u_heat_joint) v_heat += w[k];
  }
}

// glTF's frame: bitangent = cross(normal, tangent.xyz) * tangent.w, both carried like the normal.
void tangent_frame(mat3 m, vec3 normal, vec4 tangent) {
  v_tangent = m * tangent.xyz;
  v_bitangent = m * (cross(normal, tangent.xyz) * tangent.w);
}

void main() {
  mat4 skin = mat4(1.0);
  v_heat = 0.0;
  if (u_skinned != 0) {
    skin = mat4(0.0);
    add_influences(a_joints0, a_weights0, skin);
    add_influences(a_joints1, a_weights1, skin);
    add_influences(a_joints2, a_weights2, skin);
    add_influences(a_joints3, a_weights3, skin);
  }
  vec3 position = a_position + morph_delta(0);
  mat4 model_view = u_view * u_model * skin;
  vec4 p = model_view * vec4(position, 1.0);
  v_view_pos = p.xyz;
  vec3 normal = a_normal + morph_delta(1);
  v_normal = mat3(model_view) * normal;
  // A morph's TANGENT deltas move a file tangent (w = +-1); without one it stays zero.
  tangent_frame(mat3(model_view), normal,
                a_tangent.w != 0.0 ? vec4(a_tangent.xyz + morph_delta(2), a_tangent.w) : a_tangent);
  v_uv = a_uv;
  gl_Position = u_proj * p;
}
