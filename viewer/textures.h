// pmview's images: the decoder in front of the GPU. Image bytes come from an untrusted file, so
// before stb decodes one: only the formats glTF allows (PNG, JPEG, told by their magic bytes; any
// other format stb knows, TGA, BMP, PSD, PIC, HDR, GIF..., is drawn without), the dimensions and
// decoded size read from the header (stbi_info) and checked, one decode per image however many
// texture slots use it, and every texture within a budget and GL_MAX_TEXTURE_SIZE (halved until
// it fits, or drawn without, with a message either way).
#pragma once
#include <cstdint>
#include <map>
#include <string>
#include <tuple>
#include <vector>

#include "pm/materials.h"

namespace pmview {

// The most pixels one image may declare before it is decoded (8192 x 8192, 256 MB as RGBA8).
constexpr uint64_t kMaxImagePixels = uint64_t(8192) * 8192;
// What all of a scene's textures may take (RGBA8, mipmaps included): past it, images are halved.
constexpr uint64_t kTextureBudgetBytes = uint64_t(512) << 20;

enum class ImageFormat { kPng, kJpeg, kOther };
ImageFormat image_format(const std::vector<uint8_t>& bytes);

struct DecodedImage {
  int width = 0, height = 0;
  std::vector<uint8_t> rgba;  // width * height * 4; empty: not decoded (see the message)
};

// Decodes `image` (PNG or JPEG) to RGBA8, halved until each side is <= max_size and its texture
// (with mipmaps) fits `budget_left`, which it is then charged. `message`: why it was not
// decoded, or that it was downsized ("" when neither).
DecodedImage decode_image(const pm::EncodedImage& image, int max_size, uint64_t& budget_left, std::string& message);

// GL textures of a scene's images (needs a current GL context): each image is decoded once, and
// one texture is made per image, colour space and sampler that the slots ask for.
class TextureSet {
 public:
  // `max_size`: GL_MAX_TEXTURE_SIZE (0: ask GL).
  // `quiet_empty`: an image without bytes (not arrived yet) is not said on stderr.
  explicit TextureSet(const std::vector<pm::EncodedImage>& images, int max_size = 0,
                      uint64_t budget = kTextureBudgetBytes, bool quiet_empty = false);
  // The texture of image `image` for a slot with `ref`'s sampler, or 0 (drawn without it; said
  // once per image on stderr). Textures made are appended to `made` (the caller deletes them).
  unsigned get(int image, const pm::TextureRef& ref, bool srgb, std::vector<unsigned>& made);
  int decodes() const { return decodes_; }
  uint64_t bytes() const { return budget_ - budget_left_; }  // what the decoded images take on the GPU

 private:
  const std::vector<pm::EncodedImage>& images_;
  int max_size_;
  uint64_t budget_, budget_left_;
  bool quiet_empty_;
  int decodes_ = 0;
  std::map<int, DecodedImage> decoded_;  // by image; an empty one: refused
  std::map<std::tuple<int, bool, int, int, int, int>, unsigned> textures_;
};

}  // namespace pmview
