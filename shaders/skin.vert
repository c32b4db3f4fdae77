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

uniform samplerBuffer u_palette;
uniform int u_skinned;     // 0: u_model alone
uniform mat4 u_model;      // applied after skinning
uniform mat4 u_view;
uniform mat4 u_proj;
uniform int u_heat_joint;  // joint whose weight is shown as a heat map, -1 for none

out vec3 v_view_pos;
out vec3 v_normal;
out float v_heat;
out vec2 v_uv;

mat4 joint_matrix(uint j) {
  int b = int(j) * 4;
  return mat4(texelFetch(u_palette, b), texelFetch(u_palette, b + 1), texelFetch(u_palette, b + 2),
              texelFetch(u_palette, b + 3));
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
  mat4 model_view = u_view * u_model * skin;
  vec4 p = model_view * vec4(a_position, 1.0);
  v_view_pos = p.xyz;
  v_normal = mat3(model_view) * a_normal;
  v_uv = a_uv;
  gl_Position = u_proj * p;
}
