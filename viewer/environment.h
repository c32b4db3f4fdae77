// The built-in lighting environment for material shading, made procedurally (no file): a sky
// that runs from a pale horizon to a blue zenith over a warm grey ground, and a sun. The sky is
// prefiltered on the CPU for image-based lighting: its diffuse irradiance as 9 spherical harmonic
// coefficients, its specular part as an equirectangular map whose mip level k is the sky blurred
// by a GGX lobe of roughness k / (levels - 1) (the split-sum approximation's first half). The sun
// is a directional light (sharp highlights at any roughness); the renderer turns both about world
// up by DrawOptions::environment_yaw. Standard library + GLM only, so tests can check it.
#pragma once
#include <array>
#include <vector>

#include <glm/glm.hpp>

namespace pmview {

// Radiance of the sky (and the ground below the horizon) seen along world direction `d` (unit).
glm::vec3 sky_radiance(glm::vec3 d);
// The sun: the direction towards it (world, unit) and the irradiance it gives a surface facing it.
glm::vec3 sun_direction();
glm::vec3 sun_irradiance();

// Equirectangular mapping (u right, v down, both in [0, 1]): u = 0.5 + atan(x, -z) / 2 pi,
// v = acos(y) / pi; the shader's equirect_uv() is the same.
glm::vec2 equirect_uv(glm::vec3 d);
glm::vec3 equirect_direction(glm::vec2 uv);

struct EnvironmentMaps {
  int width = 0, height = 0;  // level 0; level k is (width >> k) x (height >> k)
  std::vector<std::vector<glm::vec3>> levels;  // RGB radiance, rows top (v = 0) first
  std::array<glm::vec3, 9> sh{};  // irradiance E(n) = sum sh[i] * Y_i(n) (cosine lobe applied)
  std::size_t bytes() const;       // as uploaded (RGB16F)
};

// The sky's maps: `levels` mip levels from width x width / 2 (6 levels from 128 x 64 by default).
EnvironmentMaps make_environment(int width = 128, int levels = 6);

// Irradiance at normal n (unit, world) from the coefficients.
glm::vec3 sh_irradiance(const std::array<glm::vec3, 9>& sh, glm::vec3 n);

}  // namespace pmview
