// glTF metallic-roughness shading (the core spec's BRDF: GGX distribution, Smith-GGX visibility,
// Schlick Fresnel, Lambert diffuse) under a directional key light and a hemisphere light (sky and
// ground colours by the normal, the specular part by the reflected direction). Included by
// mesh.frag after the #version line; everything is in view space.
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
uniform vec3 u_light_dir;    // towards the key light
uniform vec3 u_up;           // the sky's direction

const float kPi = 3.14159265;
const vec3 kKeyLight = vec3(2.0, 1.93, 1.82);
const vec3 kSky = vec3(0.50, 0.56, 0.66), kGround = vec3(0.20, 0.17, 0.14);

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

vec3 tone_map(vec3 c) {  // Reinhard on luminance-ish, then sRGB gamma
  c = c / (1.0 + c * 0.35);
  return pow(clamp(c, 0.0, 1.0), vec3(1.0 / 2.2));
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
  // Key light.
  vec3 l = u_light_dir, h = normalize(l + v);
  float nl = max(dot(n, l), 0.0), nv = max(dot(n, v), 1e-4), nh = max(dot(n, h), 0.0), vh = max(dot(v, h), 0.0);
  vec3 f = f0 + (1.0 - f0) * pow(1.0 - vh, 5.0);
  float d = a2 / (kPi * pow(nh * nh * (a2 - 1.0) + 1.0, 2.0));
  float vis = 0.5 / (nl * sqrt(nv * nv * (1.0 - a2) + a2) + nv * sqrt(nl * nl * (1.0 - a2) + a2) + 1e-5);
  vec3 color = ((1.0 - f) * diffuse / kPi + f * d * vis) * kKeyLight * nl * kPi;
  // Hemisphere light: irradiance by the normal, a rough specular term by the reflection.
  vec3 r = reflect(-v, n);
  vec3 irradiance = mix(kGround, kSky, 0.5 + 0.5 * dot(n, u_up));
  vec3 spec_env = mix(kGround, kSky, smoothstep(-0.3, 0.3, dot(r, u_up)));
  vec3 fr = f0 + (max(vec3(1.0 - roughness), f0) - f0) * pow(1.0 - nv, 5.0);
  float ao = 1.0;
  if (has_texture(3)) ao = 1.0 + u_occlusion_strength * (texture(u_occlusion_tex, texture_uv(3, uv)).r - 1.0);
  color += (diffuse * irradiance * (1.0 - fr) + spec_env * fr * (1.0 - 0.7 * roughness)) * ao;
  vec3 emissive = u_emissive;
  if (has_texture(4)) emissive *= texture(u_emissive_tex, texture_uv(4, uv)).rgb;
  color += emissive;
  return vec4(tone_map(color), u_alpha_mode == 2 ? base.a : 1.0);
}
