// glTF metallic-roughness shading (the core spec's BRDF: GGX distribution, Smith-GGX visibility,
// Schlick Fresnel, Lambert diffuse) under the built-in environment (viewer/environment.h): the sun
// as a directional light, and the sky as image-based light, its irradiance from 9 spherical
// harmonics and its specular part from the prefiltered map by roughness (split sum, with Karis's
// analytic fit of the BRDF's scale and bias). Then the exposure, a tone map and the sRGB curve.
// Included by mesh.frag after the #version line; shading is in view space.
uniform vec4 u_base_color;
uniform vec2 u_metal_rough;  // metallic, roughness factors
uniform vec3 u_emissive;
uniform float u_normal_scale;
uniform float u_occlusion_strength;
uniform int u_alpha_mode;    // 0 opaque, 1 mask, 2 blend
uniform float u_alpha_cutoff;
uniform int u_textures;      // bit k: texture k bound (base colour, metal-rough, normal, occlusion, emissive)
uniform mat3 u_uv_transform[5];  // KHR_texture_transform per texture
uniform sampler2D u_base_color_tex, u_metal_rough_tex, u_normal_tex, u_occlusion_tex, u_emissive_tex;
uniform vec3 u_light_dir;    // towards the sun, view space
uniform vec3 u_sun;          // the sun's irradiance
uniform sampler2D u_env;     // the sky, equirectangular; mip level k: roughness k / u_env_lod
uniform float u_env_lod;
uniform mat3 u_env_rot;      // view space to the environment's (world turned by its yaw)
uniform vec3 u_sh[9];        // the sky's irradiance (environment space)
uniform float u_exposure;    // linear scale, 2^stops
uniform int u_tone_map;      // 0 Khronos PBR Neutral, 1 ACES (Hill), 2 clamp

const float kPi = 3.14159265;

bool has_texture(int k) { return (u_textures & (1 << k)) != 0; }
vec2 texture_uv(int k, vec2 uv) { return (u_uv_transform[k] * vec3(uv, 1.0)).xy; }

// The normal map's tangent frame: the file's tangent and bitangent (t, b: zero when it has none),
// else one from screen-space derivatives (Schuler 2006's cotangent frame, bitangent flipped to
// glTF's convention).
vec3 perturb_normal(vec3 n, vec3 t, vec3 b, vec3 p, vec2 uv) {
  bool file_frame = dot(t, t) > 0.0 && dot(b, b) > 0.0;
  if (file_frame) {
    t = t - n * dot(n, t);
    file_frame = dot(t, t) > 0.0;  // else the file's tangent lies along the normal
  }
  if (file_frame) {
    t = normalize(t);
    vec3 nt = cross(n, t);
    b = dot(nt, b) < 0.0 ? -nt : nt;
  } else {
    vec3 dp1 = dFdx(p), dp2 = dFdy(p);
    vec2 duv1 = dFdx(uv), duv2 = dFdy(uv);
    vec3 dp2perp = cross(dp2, n), dp1perp = cross(n, dp1);
    t = dp2perp * duv1.x + dp1perp * duv2.x;
    b = dp2perp * duv1.y + dp1perp * duv2.y;
    float invmax = inversesqrt(max(dot(t, t), dot(b, b)));
    if (!(invmax < 1e30)) return n;  // degenerate uvs
    t *= invmax;
    b *= -invmax;  // glTF's v runs down the image: the map's +y (the bitangent) is towards -v
  }
  vec3 m = texture(u_normal_tex, texture_uv(2, uv)).xyz * 2.0 - 1.0;
  m.xy *= u_normal_scale;
  return normalize(mat3(t, b, n) * m);
}

// Khronos PBR Neutral (github.com/KhronosGroup/ToneMapping).
vec3 neutral(vec3 c) {
  const float start = 0.8 - 0.04, desaturation = 0.15;
  float x = min(c.r, min(c.g, c.b));
  c -= x < 0.08 ? x - 6.25 * x * x : 0.04;
  float peak = max(c.r, max(c.g, c.b));
  if (peak < start) return c;
  const float d = 1.0 - start;
  float new_peak = 1.0 - d * d / (peak + d - start);
  c *= new_peak / peak;
  float g = 1.0 - 1.0 / (desaturation * (peak - new_peak) + 1.0);
  return mix(c, vec3(new_peak), g);
}

// ACES filmic (Stephen Hill's fit, as the Khronos Sample Viewer has it, exposure / 0.6).
vec3 aces(vec3 c) {
  const mat3 in_mat = mat3(0.59719, 0.07600, 0.02840, 0.35458, 0.90834, 0.13383, 0.04823, 0.01566, 0.83777);
  const mat3 out_mat = mat3(1.60475, -0.10208, -0.00327, -0.53108, 1.10813, -0.07276, -0.07367, -0.00605, 1.07602);
  vec3 v = in_mat * (c / 0.6);
  v = (v * (v + 0.0245786) - 0.000090537) / (v * (0.983729 * v + 0.4329510) + 0.238081);
  return out_mat * v;
}

vec3 linear_to_srgb(vec3 c) {
  c = clamp(c, 0.0, 1.0);
  return mix(12.92 * c, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(vec3(0.0031308), c));
}

vec3 tone_map(vec3 c) {
  c *= u_exposure;
  c = u_tone_map == 0 ? neutral(c) : u_tone_map == 1 ? aces(c) : c;
  return linear_to_srgb(c);
}

vec3 sh_irradiance(vec3 n) {
  return max(u_sh[0] * 0.282095 + u_sh[1] * (0.488603 * n.y) + u_sh[2] * (0.488603 * n.z) + u_sh[3] * (0.488603 * n.x) +
             u_sh[4] * (1.092548 * n.x * n.y) + u_sh[5] * (1.092548 * n.y * n.z) + u_sh[6] * (0.315392 * (3.0 * n.z * n.z - 1.0)) +
             u_sh[7] * (1.092548 * n.x * n.z) + u_sh[8] * (0.546274 * (n.x * n.x - n.y * n.y)), vec3(0.0));
}

// viewer/environment.cpp's equirect_uv().
vec3 environment(vec3 d, float roughness) {
  vec2 uv = vec2(0.5 + atan(d.x, -d.z) / (2.0 * kPi), acos(clamp(d.y, -1.0, 1.0)) / kPi);
  return textureLod(u_env, uv, roughness * u_env_lod).rgb;
}

// Karis's analytic fit of the split sum's BRDF integral: (scale, bias) of f0.
vec2 env_brdf(float roughness, float nv) {
  const vec4 c0 = vec4(-1.0, -0.0275, -0.572, 0.022), c1 = vec4(1.0, 0.0425, 1.04, -0.04);
  vec4 r = roughness * c0 + c1;
  float a004 = min(r.x * r.x, exp2(-9.28 * nv)) * r.x + r.y;
  return vec2(-1.04, 1.04) * a004 + r.zw;
}

// Returns the shaded colour (sRGB) and alpha; discards masked-out fragments. t, b: the file's
// tangent frame (zero: none).
vec4 shade_material(vec3 n, vec3 t, vec3 b, vec3 p, vec2 uv) {
  vec4 base = u_base_color;
  if (has_texture(0)) base *= texture(u_base_color_tex, texture_uv(0, uv));
  if (u_alpha_mode == 1 && base.a < u_alpha_cutoff) discard;
  float metallic = u_metal_rough.x, roughness = u_metal_rough.y;
  if (has_texture(1)) {
    vec4 mr = texture(u_metal_rough_tex, texture_uv(1, uv));
    roughness *= mr.g;
    metallic *= mr.b;
  }
  metallic = clamp(metallic, 0.0, 1.0);
  roughness = clamp(roughness, 0.04, 1.0);
  if (has_texture(2)) n = perturb_normal(n, t, b, p, uv);
  vec3 v = normalize(-p);
  if (dot(n, v) < 0.0) n = normalize(n - 1.01 * dot(n, v) * v);  // normals facing away at silhouettes
  vec3 f0 = mix(vec3(0.04), base.rgb, metallic);
  vec3 diffuse = base.rgb * (1.0 - metallic);
  float a = roughness * roughness, a2 = a * a;
  // The sun.
  vec3 l = u_light_dir, h = normalize(l + v);
  float nl = max(dot(n, l), 0.0), nv = max(dot(n, v), 1e-4), nh = max(dot(n, h), 0.0), vh = max(dot(v, h), 0.0);
  vec3 f = f0 + (1.0 - f0) * pow(1.0 - vh, 5.0);
  float d = a2 / (kPi * pow(nh * nh * (a2 - 1.0) + 1.0, 2.0));
  float vis = 0.5 / (nl * sqrt(nv * nv * (1.0 - a2) + a2) + nv * sqrt(nl * nl * (1.0 - a2) + a2) + 1e-5);
  vec3 color = ((1.0 - f) * diffuse / kPi + f * d * vis) * u_sun * nl;
  // The sky: diffuse irradiance by the normal, prefiltered specular by the reflection.
  vec3 fr = f0 + (max(vec3(1.0 - roughness), f0) - f0) * pow(1.0 - nv, 5.0);
  vec2 ab = env_brdf(roughness, nv);
  vec3 irradiance = sh_irradiance(u_env_rot * n);
  vec3 specular = environment(u_env_rot * reflect(-v, n), roughness) * (f0 * ab.x + ab.y);
  float ao = 1.0;
  if (has_texture(3)) ao = 1.0 + u_occlusion_strength * (texture(u_occlusion_tex, texture_uv(3, uv)).r - 1.0);
  color += (diffuse * (1.0 - fr) * irradiance / kPi + specular) * ao;
  vec3 emissive = u_emissive;
  if (has_texture(4)) emissive *= texture(u_emissive_tex, texture_uv(4, uv)).rgb;
  color += emissive;
  return vec4(tone_map(color), u_alpha_mode == 2 ? base.a : 1.0);
}
