// One GL 3.3 core renderer for the window and the headless context: uploads a ViewModel's meshes,
// keeps their index and (geomorphed) vertex buffers in step through dirty ranges, draws them
// with GPU skinning, and times the draw with GL timer queries.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "context.h"
#include "view_model.h"

namespace pmview {

struct Camera {
  glm::vec3 target{0};
  float distance = 1;  // model units from target
  float yaw = 0.0f, pitch = 0.15f;  // radians
  float fovy = 0.785398f;
  glm::vec3 eye() const;
  glm::mat4 view() const;
  glm::mat4 proj(float aspect, float radius) const;  // near/far fitted to a sphere of radius at target
};

enum class Shading { kShaded = 0, kFacets = 1, kSilhouette = 2, kFaceLevel = 3, kHeat = 4 };

struct DrawOptions {
  Shading shading = Shading::kShaded;
  bool wireframe = false;  // overlay
  int heat_joint = -1;
  glm::vec4 color{0.8f, 0.78f, 0.72f, 1.0f};
  glm::vec4 background{0.12f, 0.12f, 0.14f, 1.0f};
};

class Renderer {
 public:
  Renderer() = default;
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;
  ~Renderer();

  // Loads GL through `context` (current) and compiles the shaders; false with *error on failure.
  bool init(const GlContext& context, std::string* error);
  // Creates the buffers of every mesh of `model` (which must outlive the next upload()).
  void upload(const ViewModel& model);
  // Writes what changed since the last sync (index and geomorph dirty ranges) and clears them.
  void sync(ViewModel& model);
  // Clears and draws the model as posed. Returns the GPU time of the draw in ms (timer query;
  // waits for it).
  double draw(const ViewModel& model, const Camera& camera, const DrawOptions& options, int width, int height);
  // Waits until the GL has finished every command (for wall-clock draw times: llvmpipe's timer
  // queries can miss the deferred rasterisation).
  void finish() const;
  // Per-face values (ViewModel::DomainView::face_level layout) of domain d, for highlights.
  void set_face_values(std::size_t domain, const std::vector<float>& values);

  // RGBA8 pixels of the current framebuffer, top row first.
  std::vector<uint8_t> read_pixels(int width, int height) const;
  // The live index buffer of domain d as the GPU holds it (tests).
  std::vector<uint32_t> read_indices(std::size_t domain) const;

 private:
  struct Mesh {
    unsigned vao = 0, positions = 0, normals = 0, joints = 0, weights = 0, indices = 0;
    unsigned face_buffer = 0, face_texture = 0;
    unsigned morph_buffer = 0, morph_texture = 0;  // POSITION deltas, target after target
    std::size_t index_count = 0, vertex_count = 0, targets = 0;
  };
  Mesh make_mesh(const std::vector<glm::vec3>& positions, const std::vector<glm::vec3>& normals,
                 const std::vector<pm::JointSet>& joints, const std::vector<pm::WeightSet>& weights,
                 const std::vector<uint32_t>& indices, const std::vector<float>& face_values,
                 const std::vector<pm::VertexAttribute>& attributes);
  void set_morph(const Mesh& m, const std::vector<float>& weights);
  void free_mesh(Mesh& m);
  void set_palette(const std::vector<glm::mat4>& joints);
  unsigned program_ = 0, palette_buffer_ = 0, palette_texture_ = 0, query_ = 0;
  int u_palette_ = -1, u_skinned_ = -1, u_model_ = -1, u_view_ = -1, u_proj_ = -1, u_heat_ = -1, u_mode_ = -1, u_color_ = -1,
      u_face_value_ = -1, u_face_begin_ = -1, u_morph_ = -1, u_morph_count_ = -1, u_morph_stride_ = -1,
      u_morph_target_ = -1, u_morph_weight_ = -1;
  std::vector<Mesh> domain_meshes_, plain_meshes_;
  bool ready_ = false;
};

}  // namespace pmview
