// pmview's image gate (viewer/textures.h): only PNG and JPEG, dimensions checked before decoding,
// one decode per image, downsizing to the GPU's limit and the texture budget; and pmview
// --headless on tests/data/odd/odd_images_hostile.glb within a bounded peak memory.
#include <gtest/gtest.h>

#include <stb_image_write.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <string>
#include <vector>

#include "textures.h"

namespace pmview {
namespace {

std::vector<uint8_t> png(int w, int h) {
  std::vector<uint8_t> px(std::size_t(w) * std::size_t(h) * 4, 200), out;
  stbi_write_png_to_func(
      [](void* ctx, void* data, int size) {
        auto* v = static_cast<std::vector<uint8_t>*>(ctx);
        v->insert(v->end(), static_cast<uint8_t*>(data), static_cast<uint8_t*>(data) + size);
      },
      &out, w, h, 4, px.data(), w * 4);
  return out;
}

pm::EncodedImage image(std::vector<uint8_t> bytes) { return {"test", "", std::move(bytes)}; }

TEST(Textures, OnlyPngAndJpegAreDecoded) {
  EXPECT_EQ(image_format(png(2, 2)), ImageFormat::kPng);
  EXPECT_EQ(image_format({0xff, 0xd8, 0xff, 0xe0}), ImageFormat::kJpeg);
  // An 18-byte TGA header of 16384 x 16384: stb would allocate 1 GB for it.
  std::vector<uint8_t> tga = {0, 0, 2, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0x40, 0, 0x40, 32, 8};
  EXPECT_EQ(image_format(tga), ImageFormat::kOther);
  uint64_t budget = kTextureBudgetBytes;
  std::string message;
  EXPECT_TRUE(decode_image(image(tga), 4096, budget, message).rgba.empty());
  EXPECT_EQ(message, "not PNG or JPEG, the formats glTF allows");
  EXPECT_EQ(budget, kTextureBudgetBytes);
}

TEST(Textures, HugeDeclaredDimensionsAreRefusedBeforeDecoding) {
  // A JPEG header declaring 20000 x 20000, no data.
  std::vector<uint8_t> jpeg = {0xFF, 0xD8, 0xFF, 0xC0, 0x00, 0x11, 0x08, 0x4E, 0x20, 0x4E, 0x20,
                               3,    1,    0x22, 0,    2,    0x11, 1,    3,    0x11, 1};
  uint64_t budget = kTextureBudgetBytes;
  std::string message;
  EXPECT_TRUE(decode_image(image(jpeg), 16384, budget, message).rgba.empty());
  EXPECT_EQ(message, "20000x20000 is over pmview's limit of 64 Mpixels (256 MB decoded)");
}

TEST(Textures, ImagesAreHalvedToTheGpuLimitAndTheBudget) {
  uint64_t budget = kTextureBudgetBytes;
  std::string message;
  DecodedImage d = decode_image(image(png(64, 48)), 16, budget, message);
  EXPECT_EQ(d.width, 16);
  EXPECT_EQ(d.height, 12);
  EXPECT_EQ(message, "downsized from 64x48 to 16x12 (GL_MAX_TEXTURE_SIZE 16, texture budget 512 MB)");
  EXPECT_EQ(budget, kTextureBudgetBytes - 16 * 12 * 4 * 4 / 3);
  uint64_t small = 32 * 24 * 4 * 4 / 3;  // room for the texture of the image halved once
  d = decode_image(image(png(64, 48)), 4096, small, message);
  EXPECT_EQ(d.width, 32);
  EXPECT_EQ(d.height, 24);
  uint64_t none = 0;
  EXPECT_TRUE(decode_image(image(png(64, 48)), 4096, none, message).rgba.empty());
  EXPECT_EQ(message, "no texture budget left (512 MB for all textures)");
}

// 125 texture slots of one 2048 x 2048 PNG and three hostile images: one decode, three messages,
// and a bounded peak (before: 2.8 GB for the slots, 2-3 GB for each hostile header).
TEST(Textures, PmviewHeadlessDecodesEachImageOnceWithinBoundedMemory) {
  const std::string input = std::string(PM_SOURCE_DIR) + "/tests/data/odd/odd_images_hostile.glb";
  const std::string log = testing::TempDir() + "/images_hostile.log";
  const pid_t pid = fork();
  if (pid == 0) {
    std::freopen(log.c_str(), "w", stdout);
    std::freopen(log.c_str(), "a", stderr);
    execl(PMVIEW, PMVIEW, "--headless", "--frames", "2", "--size", "32x32", "--shading", "material", input.c_str(),
          static_cast<char*>(nullptr));
    _exit(127);
  }
  int status = 0;
  rusage usage{};
  ASSERT_EQ(wait4(pid, &status, 0, &usage), pid);
  std::string output;
  if (FILE* f = std::fopen(log.c_str(), "r")) {
    char buffer[4096];
    for (std::size_t n; (n = std::fread(buffer, 1, sizeof buffer, f)) > 0;) output.append(buffer, n);
    std::fclose(f);
  }
  ASSERT_TRUE(WIFEXITED(status)) << output;
  EXPECT_EQ(WEXITSTATUS(status), 0) << output;
  EXPECT_NE(output.find("20000x20000 is over pmview's limit"), std::string::npos) << output;
  EXPECT_NE(output.find("16384x16384 is over pmview's limit"), std::string::npos) << output;
  EXPECT_NE(output.find("not PNG or JPEG, the formats glTF allows"), std::string::npos) << output;
  // 190 MB here; ASan's shadow memory and quarantine double a sanitized build's resident size.
#ifdef PM_SANITIZED
  const long limit_mb = 600;
#else
  const long limit_mb = 400;
#endif
  EXPECT_LT(usage.ru_maxrss, limit_mb * 1024) << "peak " << usage.ru_maxrss / 1024 << " MB\n" << output;
}

}  // namespace
}  // namespace pmview
