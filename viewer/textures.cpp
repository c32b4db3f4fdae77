#include "textures.h"

#include <glad/gl.h>
#include <stb_image.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <limits>

namespace pmview {
namespace {

// RGBA8 bytes of a w x h texture with its mipmap chain (about 4/3 of the base level).
uint64_t texture_bytes(uint64_t w, uint64_t h) { return w * h * 4 * 4 / 3; }

// One 2x2 box-filter halving (odd sides round up, the last row/column repeated).
DecodedImage halve(const DecodedImage& in) {
  DecodedImage out;
  out.width = (in.width + 1) / 2;
  out.height = (in.height + 1) / 2;
  out.rgba.resize(std::size_t(out.width) * std::size_t(out.height) * 4);
  for (int y = 0; y < out.height; ++y)
    for (int x = 0; x < out.width; ++x)
      for (int c = 0; c < 4; ++c) {
        unsigned sum = 0;
        for (int dy = 0; dy < 2; ++dy)
          for (int dx = 0; dx < 2; ++dx) {
            const int sx = std::min(2 * x + dx, in.width - 1), sy = std::min(2 * y + dy, in.height - 1);
            sum += in.rgba[(std::size_t(sy) * std::size_t(in.width) + std::size_t(sx)) * 4 + std::size_t(c)];
          }
        out.rgba[(std::size_t(y) * std::size_t(out.width) + std::size_t(x)) * 4 + std::size_t(c)] = uint8_t((sum + 2) / 4);
      }
  return out;
}

}  // namespace

ImageFormat image_format(const std::vector<uint8_t>& b) {
  static const uint8_t kPng[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (b.size() >= 8 && std::memcmp(b.data(), kPng, 8) == 0) return ImageFormat::kPng;
  if (b.size() >= 3 && b[0] == 0xff && b[1] == 0xd8 && b[2] == 0xff) return ImageFormat::kJpeg;
  return ImageFormat::kOther;
}

DecodedImage decode_image(const pm::EncodedImage& image, int max_size, uint64_t& budget_left, std::string& message) {
  DecodedImage out;
  message.clear();
  if (image.bytes.empty()) {
    message = "no bytes";
    return out;
  }
  if (image_format(image.bytes) == ImageFormat::kOther) {
    message = "not PNG or JPEG, the formats glTF allows";
    return out;
  }
  if (image.bytes.size() > uint64_t(std::numeric_limits<int>::max())) {
    message = "over 2 GB of encoded bytes";
    return out;
  }
  int w = 0, h = 0, n = 0;
  if (!stbi_info_from_memory(image.bytes.data(), int(image.bytes.size()), &w, &h, &n) || w <= 0 || h <= 0) {
    message = std::string("unreadable header (") + (stbi_failure_reason() ? stbi_failure_reason() : "?") + ")";
    return out;
  }
  if (uint64_t(w) * uint64_t(h) > kMaxImagePixels) {
    message = std::to_string(w) + "x" + std::to_string(h) + " is over pmview's limit of " +
              std::to_string(kMaxImagePixels >> 20) + " Mpixels (" + std::to_string((kMaxImagePixels * 4) >> 20) +
              " MB decoded)";
    return out;
  }
  // The smallest halving that fits the GPU and the budget left, known before decoding.
  int levels = 0;
  uint64_t fw = uint64_t(w), fh = uint64_t(h);
  while ((max_size > 0 && (fw > uint64_t(max_size) || fh > uint64_t(max_size))) || texture_bytes(fw, fh) > budget_left) {
    if (fw == 1 && fh == 1) {
      message = "no texture budget left (" + std::to_string(kTextureBudgetBytes >> 20) + " MB for all textures)";
      return out;
    }
    fw = (fw + 1) / 2, fh = (fh + 1) / 2, ++levels;
  }
  stbi_uc* px = stbi_load_from_memory(image.bytes.data(), int(image.bytes.size()), &w, &h, &n, 4);
  if (!px) {
    message = std::string("not decoded (") + (stbi_failure_reason() ? stbi_failure_reason() : "?") + ")";
    return out;
  }
  out.width = w;
  out.height = h;
  out.rgba.assign(px, px + std::size_t(w) * std::size_t(h) * 4);
  stbi_image_free(px);
  for (int k = 0; k < levels; ++k) out = halve(out);
  if (levels)
    message = "downsized from " + std::to_string(w) + "x" + std::to_string(h) + " to " + std::to_string(out.width) +
              "x" + std::to_string(out.height) + " (GL_MAX_TEXTURE_SIZE " + std::to_string(max_size) +
              ", texture budget " + std::to_string(kTextureBudgetBytes >> 20) + " MB)";
  budget_left -= texture_bytes(uint64_t(out.width), uint64_t(out.height));
  return out;
}

TextureSet::TextureSet(const std::vector<pm::EncodedImage>& images, int max_size, uint64_t budget, bool quiet_empty)
    : images_(images), max_size_(max_size), budget_(budget), budget_left_(budget), quiet_empty_(quiet_empty) {
  if (max_size_ <= 0) {
    GLint size = 0;
    glGetIntegerv(GL_MAX_TEXTURE_SIZE, &size);
    max_size_ = size > 0 ? size : 2048;
  }
}

unsigned TextureSet::get(int image, const pm::TextureRef& ref, bool srgb, std::vector<unsigned>& made) {
  if (image < 0 || std::size_t(image) >= images_.size()) return 0;
  auto d = decoded_.find(image);
  if (d == decoded_.end()) {
    std::string message;
    ++decodes_;
    d = decoded_.emplace(image, decode_image(images_[std::size_t(image)], max_size_, budget_left_, message)).first;
    const std::string& given = images_[std::size_t(image)].name;
    const std::string name = "image " + std::to_string(image) + (given.empty() ? "" : " '" + given + "'");
    if (d->second.rgba.empty() && quiet_empty_ && images_[std::size_t(image)].bytes.empty()) {
      // not arrived yet (streaming)
    } else if (d->second.rgba.empty())
      std::fprintf(stderr, "pmview: %s: %s; drawn without it\n", name.c_str(), message.c_str());
    else if (!message.empty())
      std::fprintf(stderr, "pmview: %s: %s\n", name.c_str(), message.c_str());
  }
  const DecodedImage& px = d->second;
  if (px.rgba.empty()) return 0;
  const auto key = std::make_tuple(image, srgb, ref.mag_filter, ref.min_filter, ref.wrap_s, ref.wrap_t);
  if (auto t = textures_.find(key); t != textures_.end()) return t->second;
  unsigned t = 0;
  glGenTextures(1, &t);
  glBindTexture(GL_TEXTURE_2D, t);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glTexImage2D(GL_TEXTURE_2D, 0, srgb ? GL_SRGB8_ALPHA8 : GL_RGBA8, px.width, px.height, 0, GL_RGBA, GL_UNSIGNED_BYTE,
               px.rgba.data());
  glGenerateMipmap(GL_TEXTURE_2D);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, ref.mag_filter ? ref.mag_filter : GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, ref.min_filter ? ref.min_filter : GL_LINEAR_MIPMAP_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, ref.wrap_s);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, ref.wrap_t);
  textures_.emplace(key, t);
  made.push_back(t);
  return t;
}

}  // namespace pmview
