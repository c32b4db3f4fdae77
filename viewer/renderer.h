// One GL 3.3 core renderer for the window and the headless context: uploads ViewModels' meshes
// and materials, keeps their index and (geomorphed) vertex buffers in step through dirty ranges,
// draws them with GPU skinning and glTF metallic-roughness shading, and times the draw with GL
// timer queries. A crowd is a list of ViewModels over one container: the instances without a
// Geomorph share one vertex buffer per domain and own only their index buffers.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "context.h"
#include "pm/materials.h"
#include "view_model.h"

namespace pmview {

struct Camera {
  glm::vec3 target{0};
  float distance = 1;  // model units from target
  float yaw = 0.0f, pitch = 0.15f;  // radians
  float fovy = 0.785398f;
  glm::vec2 pan{0};  // screen-space shift of the target, model units (right, up)
  glm::vec3 eye() const;      // before the pan
  glm::vec3 look_at() const;  // target moved by pan
  glm::vec3 position() const { return eye() + (look_at() - target); }  // the eye, panned
  glm::mat4 view() const;
  glm::mat4 proj(float aspect, float radius) const;  // near/far fitted to a sphere of radius at target
};

// kMaterial: the file's glTF materials (the default); kShaded: one colour, vertex normals;
// kFacets: one colour, facet normals; kSilhouette: flat; kFaceLevel: colour by vanishing level;
// kHeat: one joint's weight.
enum class Shading { kShaded = 0, kFacets = 1, kSilhouette = 2, kFaceLevel = 3, kHeat = 4, kMaterial = 6 };

// The HDR colour's mapping to the display (after the exposure): Khronos PBR Neutral (the
// default: base colours stay as authored up to 0.8), ACES (Hill's fit of the filmic curve), or
// clamp only.
enum class ToneMap { kNeutral = 0, kAces = 1, kNone = 2 };

struct DrawOptions {
  Shading shading = Shading::kMaterial;
  bool wireframe = false;  // overlay
  int heat_joint = 0;  // kHeat: joint index in the skin (the first, not none)
  glm::vec4 color{0.8f, 0.78f, 0.72f, 1.0f};
  glm::vec4 background{0.12f, 0.12f, 0.14f, 1.0f};
  bool clear = true;
  glm::ivec4 viewport{0};  // x, y, w, h (GL, from the bottom left); w == 0: the whole framebuffer
  // Overlay the face values >= 2 of the first model (ViewModel's collapse highlight: 2 the faces
  // the next collapse removes, magenta; 3 the faces whose corners it moves, cyan) on any shading:
  // pulsing fills with solid outlines (a sliver shows as its edges), faintly through whatever
  // hides them.
  bool highlight = false;
  float time = 0;  // seconds, for the highlight's pulse
  float exposure = 0;  // stops
  ToneMap tone_map = ToneMap::kNeutral;
  float environment_yaw = 0;  // radians: turns the built-in environment (and its sun) about world up
  // The ground grid: w > 0 draws lines of spacing w over a square of half size 10 w centred on
  // (x, z) at height y (world units), depth-tested against the model.
  glm::vec4 grid{0};
};

// What the last draw() drew.
struct DrawStats {
  std::size_t draw_calls = 0, triangles = 0;
};

class Renderer {
 public:
  Renderer() = default;
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;
  ~Renderer();

  // Loads GL through `context` (current) and compiles the shaders; false with *error on failure.
  bool init(const GlContext& context, std::string* error);
  // Streaming: the images have not arrived yet, so one without bytes is drawn without it silently
  // (not said on stderr at every rebuild).
  bool images_pending = false;
  // Creates the buffers of every mesh of the models and the textures of their materials (models
  // must outlive the next upload(); all share the first one's container).
  void upload(const std::vector<ViewModel*>& models);
  void upload(ViewModel& model) { upload(std::vector<ViewModel*>{&model}); }
  // Writes what changed since the last sync (index and geomorph dirty ranges) and clears them.
  void sync();
  // Clears and draws the uploaded models as posed, each at its offset(). Returns the GPU time of
  // the draw in ms (timer query; waits for it).
  double draw(const Camera& camera, const DrawOptions& options, int width, int height);
  // Waits until the GL has finished every command (for wall-clock draw times: llvmpipe's timer
  // queries can miss the deferred rasterisation).
  void finish() const;
  // Per-face values (ViewModel::DomainView::face_level layout) of domain d of the first model.
  void set_face_values(std::size_t domain, const std::vector<float>& values);
  // Lines in world space (the skeleton overlay), drawn over the model without depth test.
  void draw_lines(const Camera& camera, const std::vector<glm::vec3>& points, glm::vec4 color, const DrawOptions& options,
                  int width, int height);

  // RGBA8 pixels of the current framebuffer (a w x h box from GL's x, y), top row first.
  std::vector<uint8_t> read_pixels(int width, int height, int x = 0, int y = 0) const;
  // The live index buffer of domain d of the first model as the GPU holds it (tests).
  std::vector<uint32_t> read_indices(std::size_t domain) const;
  // Bytes of GL buffers owned by model i alone (index buffers, and vertex buffers unless shared).
  std::size_t instance_bytes(std::size_t i) const;
  std::size_t shared_bytes() const;  // vertex buffers shared by instances without a Geomorph
  // Every GL buffer and texture this holds (models, materials' textures, the environment).
  std::size_t gpu_bytes() const;
  const DrawStats& last_draw() const { return stats_; }

 private:
  struct Vertices {  // one domain's (or plain primitive's) vertex attributes
    unsigned positions = 0, normals = 0, joints = 0, weights = 0, uvs = 0;
    unsigned tangents = 0;  // the file's TANGENT (absent: the normal map derives a frame)
    unsigned morph_buffer = 0, morph_texture = 0;  // deltas, target after target (skin.vert's layout)
    int morph_slots = 0;                             // per target: 1 POSITION, 2 + NORMAL, 3 + TANGENT
    std::size_t bytes = 0, vertex_count = 0, targets = 0;
  };
  struct Mesh {
    unsigned vao = 0, indices = 0, face_buffer = 0, face_texture = 0;
    int vertices = -1;  // into vertices_
    std::size_t index_count = 0, bytes = 0;
  };
  struct Instance {
    ViewModel* model = nullptr;
    std::vector<Mesh> domains, plain;
  };
  struct GpuMaterial {
    pm::Material m;
    unsigned textures[5] = {0, 0, 0, 0, 0};  // base colour, metallic-roughness, normal, occlusion, emissive
  };
  int make_vertices(const std::vector<glm::vec3>& positions, const std::vector<glm::vec3>& normals,
                    const std::vector<pm::JointSet>& joints, const std::vector<pm::WeightSet>& weights,
                    const std::vector<glm::vec2>& uvs, const std::vector<pm::VertexAttribute>& attributes,
                    const std::vector<glm::vec4>& tangents);
  void set_morph(const Vertices& v, const std::vector<float>& weights);
  Mesh make_mesh(int vertices, const std::vector<uint32_t>& indices, const std::vector<float>& face_values);
  void free_all();
  void upload_materials(const pm::Scene& scene);
  void bind_material(int material, bool material_mode);
  void set_palette(const std::vector<glm::mat4>& joints);
  glm::ivec4 viewport(const DrawOptions& o, int width, int height) const;
  float view_radius(const Camera& camera) const;
  void set_camera(const Camera& camera, glm::ivec4 viewport, float radius);
  void set_environment(const glm::mat4& view, const DrawOptions& o);
  void draw_grid(const DrawOptions& o);
  bool init_environment();
  unsigned env_texture_ = 0;
  std::size_t env_bytes_ = 0, texture_bytes_ = 0;
  std::array<glm::vec3, 9> env_sh_{};
  float env_lod_ = 0;
  DrawStats stats_;
  unsigned program_ = 0, palette_buffer_ = 0, palette_texture_ = 0, query_ = 0, line_vao_ = 0, line_buffer_ = 0;
  std::vector<glm::vec4> morph_staging_;  // sync()'s dirty morph deltas, kept between frames
  int u_palette_ = -1, u_skinned_ = -1, u_model_ = -1, u_view_ = -1, u_proj_ = -1, u_heat_ = -1, u_mode_ = -1, u_color_ = -1,
      u_face_value_ = -1, u_face_begin_ = -1, u_light_dir_ = -1, u_sun_ = -1, u_env_ = -1, u_env_lod_ = -1,
      u_env_rot_ = -1, u_sh_ = -1, u_exposure_ = -1, u_tone_map_ = -1, u_pulse_ = -1, u_morph_ = -1, u_morph_count_ = -1,
      u_morph_stride_ = -1, u_morph_slots_ = -1, u_morph_target_ = -1, u_morph_weight_ = -1;
  std::vector<Vertices> vertices_;
  std::vector<Instance> instances_;
  std::vector<GpuMaterial> materials_;
  std::vector<unsigned> textures_;
  struct MaterialUniforms {
    int base_color = -1, metal_rough = -1, emissive = -1, normal_scale = -1, occlusion_strength = -1, alpha_mode = -1,
        alpha_cutoff = -1, textures = -1, uv_transform = -1;
  } mu_;
  bool ready_ = false;
};

}  // namespace pmview
