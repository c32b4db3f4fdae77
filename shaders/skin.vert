#version 330 core
// Linear blend skinning with up to 8 influences; the joint palette is a texture buffer of
// RGBA32F texels, 4 per joint (matrix columns), so any number of joints fits (>= 256 needed).
layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in uvec4 a_joints0;
layout(location = 3) in uvec4 a_joints1;
layout(location = 4) in vec4 a_weights0;
layout(location = 5) in vec4 a_weights1;
layout(location = 6) in vec2 a_uv;  // TEXCOORD_0 (0, 0 when absent)
layout(location = 7) in vec4 a_tangent;  // TANGENT (0 when absent)

uniform samplerBuffer u_palette;
uniform int u_skinned;     // 0: u_model alone
uniform mat4 u_model;      // applied after skinning
uniform mat4 u_view;
uniform mat4 u_proj;
uniform int u_heat_joint;  // joint whose weight is shown as a heat map, -1 for none
// Morph targets (applied before skinning, as glTF orders them): POSITION deltas in a texture
// buffer of RGBA32F texels (w unused), target k's delta of vertex v at k * u_morph_stride + v; the up to 8
// targets with a non-zero weight are listed with their weights.
uniform samplerBuffer u_morph;
uniform int u_morph_count;
uniform int u_morph_stride;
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
    for (int k = 0; k < 4; ++k) {
      if (a_weights0[k] != 0.0) skin += a_weights0[k] * joint_matrix(a_joints0[k]);
      if (a_weights1[k] != 0.0) skin += a_weights1[k] * joint_matrix(a_joints1[k]);
      if (int(a_joints0[k]) == u_heat_joint) v_heat += a_weights0[k];
      if (int(a_joints1[k]) == u_heat_joint) v_heat += a_weights1[k];
    }
  }
  vec3 position = a_position;
  for (int k = 0; k < u_morph_count; ++k)
    position += u_morph_weight[k] * texelFetch(u_morph, u_morph_target[k] * u_morph_stride + gl_VertexID).xyz;
  mat4 model_view = u_view * u_model * skin;
  vec4 p = model_view * vec4(position, 1.0);
  v_view_pos = p.xyz;
  v_normal = mat3(model_view) * a_normal;
  tangent_frame(mat3(model_view), a_normal, a_tangent);
  v_uv = a_uv;
  gl_Position = u_proj * p;
}
