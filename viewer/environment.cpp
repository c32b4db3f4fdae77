#include "environment.h"

#include <algorithm>
#include <cmath>

namespace pmview {
namespace {

constexpr float kPi = 3.14159265f;

// The real spherical harmonics of bands 0 to 2 at unit direction d.
std::array<float, 9> sh_basis(glm::vec3 d) {
  return {0.282095f,
          0.488603f * d.y,
          0.488603f * d.z,
          0.488603f * d.x,
          1.092548f * d.x * d.y,
          1.092548f * d.y * d.z,
          0.315392f * (3.0f * d.z * d.z - 1.0f),
          1.092548f * d.x * d.z,
          0.546274f * (d.x * d.x - d.y * d.y)};
}

// One level of the sky sampled at texel centres, with each texel's solid angle.
struct Sampled {
  int width = 0, height = 0;
  std::vector<glm::vec3> radiance, direction;
  std::vector<float> solid_angle;
};

Sampled sample_sky(int width, int height) {
  Sampled s;
  s.width = width;
  s.height = height;
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const glm::vec2 uv((float(x) + 0.5f) / float(width), (float(y) + 0.5f) / float(height));
      const glm::vec3 d = equirect_direction(uv);
      s.direction.push_back(d);
      s.radiance.push_back(sky_radiance(d));
      s.solid_angle.push_back((2.0f * kPi / float(width)) * (kPi / float(height)) * std::sin(uv.y * kPi));
    }
  return s;
}

// The sky seen by a mirror-like lobe of GGX roughness r around each texel's direction (normal =
// view = reflection, the split-sum assumption): the integral of L(l) D(h) (n.l), normalised.
std::vector<glm::vec3> prefilter(const Sampled& src, int width, int height, float roughness) {
  const float a = roughness * roughness, a2 = a * a;
  std::vector<glm::vec3> out;
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const glm::vec3 r = equirect_direction(glm::vec2((float(x) + 0.5f) / float(width), (float(y) + 0.5f) / float(height)));
      glm::vec3 sum(0.0f);
      float weight = 0.0f;
      for (std::size_t i = 0; i < src.direction.size(); ++i) {
        const float nl = glm::dot(r, src.direction[i]);
        if (nl <= 0.0f) continue;
        const float nh = std::sqrt(0.5f * (1.0f + nl));  // the half vector's cosine to r
        const float q = nh * nh * (a2 - 1.0f) + 1.0f;
        const float w = nl * a2 / (kPi * q * q) * src.solid_angle[i];
        sum += w * src.radiance[i];
        weight += w;
      }
      out.push_back(weight > 0.0f ? sum / weight : sky_radiance(r));
    }
  return out;
}

}  // namespace

glm::vec3 sun_direction() { return glm::normalize(glm::vec3(-0.4f, 0.7f, 0.6f)); }
glm::vec3 sun_irradiance() { return glm::vec3(2.6f, 2.5f, 2.35f); }

glm::vec3 sky_radiance(glm::vec3 d) {
  const glm::vec3 zenith(0.42f, 0.52f, 0.72f), horizon(0.86f, 0.88f, 0.9f), ground(0.36f, 0.33f, 0.3f), nadir(0.22f, 0.2f, 0.18f);
  const float y = std::clamp(d.y, -1.0f, 1.0f);
  const glm::vec3 sky = glm::mix(horizon, zenith, std::sqrt(std::max(y, 0.0f)));
  const glm::vec3 below = glm::mix(ground, nadir, std::sqrt(std::max(-y, 0.0f)));
  const float t = std::clamp((y + 0.04f) / 0.08f, 0.0f, 1.0f);  // a soft horizon line
  glm::vec3 c = glm::mix(below, sky, t * t * (3.0f - 2.0f * t));
  // The glow around the sun (the sun itself is the directional light).
  const float s = std::max(glm::dot(d, sun_direction()), 0.0f);
  return c + glm::vec3(1.0f, 0.9f, 0.75f) * (0.6f * std::pow(s, 48.0f) + 0.12f * std::pow(s, 6.0f));
}

glm::vec2 equirect_uv(glm::vec3 d) {
  return glm::vec2(0.5f + std::atan2(d.x, -d.z) / (2.0f * kPi), std::acos(std::clamp(d.y, -1.0f, 1.0f)) / kPi);
}

glm::vec3 equirect_direction(glm::vec2 uv) {
  const float phi = (uv.x - 0.5f) * 2.0f * kPi, theta = uv.y * kPi;
  return glm::vec3(std::sin(theta) * std::sin(phi), std::cos(theta), -std::sin(theta) * std::cos(phi));
}

std::size_t EnvironmentMaps::bytes() const {
  std::size_t n = 0;
  for (const auto& l : levels) n += l.size() * 6;  // RGB16F
  return n;
}

EnvironmentMaps make_environment(int width, int levels) {
  EnvironmentMaps m;
  m.width = width;
  m.height = width / 2;
  const Sampled src = sample_sky(std::max(width / 2, 4), std::max(width / 4, 2));
  for (int k = 0; k < levels; ++k) {
    const int w = std::max(m.width >> k, 1), h = std::max(m.height >> k, 1);
    m.levels.push_back(k == 0 ? sample_sky(w, h).radiance : prefilter(src, w, h, float(k) / float(std::max(levels - 1, 1))));
  }
  // Irradiance: the sky projected on the harmonics, each band convolved with the cosine lobe.
  const float band[9] = {kPi, 2 * kPi / 3, 2 * kPi / 3, 2 * kPi / 3, kPi / 4, kPi / 4, kPi / 4, kPi / 4, kPi / 4};
  for (std::size_t i = 0; i < src.direction.size(); ++i) {
    const std::array<float, 9> y = sh_basis(src.direction[i]);
    for (int k = 0; k < 9; ++k) m.sh[std::size_t(k)] += src.radiance[i] * (y[std::size_t(k)] * src.solid_angle[i]);
  }
  for (int k = 0; k < 9; ++k) m.sh[std::size_t(k)] *= band[k];
  return m;
}

glm::vec3 sh_irradiance(const std::array<glm::vec3, 9>& sh, glm::vec3 n) {
  const std::array<float, 9> y = sh_basis(n);
  glm::vec3 e(0.0f);
  for (int k = 0; k < 9; ++k) e += sh[std::size_t(k)] * y[std::size_t(k)];
  return glm::max(e, glm::vec3(0.0f));
}

}  // namespace pmview
