#include "renderer.h"

#include <glad/gl.h>
#include <stb_image.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/type_ptr.hpp>

#include "environment.h"
#include "pmview_shaders.h"
#include "textures.h"

namespace pmview {

glm::vec3 Camera::look_at() const {
  glm::vec3 f = glm::normalize(target - eye());
  glm::vec3 right = glm::normalize(glm::cross(f, glm::vec3(0, 1, 0)));
  return target + pan.x * right + pan.y * glm::cross(right, f);
}
glm::vec3 Camera::eye() const {
  return target + distance * glm::vec3(std::cos(pitch) * std::sin(yaw), std::sin(pitch), std::cos(pitch) * std::cos(yaw));
}
glm::mat4 Camera::view() const {
  return glm::lookAt(position(), look_at(), glm::vec3(0, 1, 0));
}
glm::mat4 Camera::proj(float aspect, float radius) const {
  // A sphere of 2 radii around the target (the model moves when animated) sits inside [near, far].
  float near = std::max(distance - 2.0f * radius, 1e-3f * distance);
  float far = distance + 2.0f * radius;
  return glm::perspective(fovy, aspect, near, far);
}

namespace {

enum TextureUnit { kPalette = 0, kFaceValues = 1, kMaterialTextures = 2 /* .. 6 */, kMorph = 7, kEnvironment = 8 };
const char* const kTextureUniforms[5] = {"u_base_color_tex", "u_metal_rough_tex", "u_normal_tex", "u_occlusion_tex", "u_emissive_tex"};

unsigned compile(GLenum type, const std::vector<const char*>& src, std::string* error) {
  unsigned s = glCreateShader(type);
  glShaderSource(s, GLsizei(src.size()), src.data(), nullptr);
  glCompileShader(s);
  int ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[4096];
    glGetShaderInfoLog(s, sizeof log, nullptr, log);
    if (error) *error = std::string(type == GL_VERTEX_SHADER ? "skin.vert: " : "mesh.frag: ") + log;
    glDeleteShader(s);
    return 0;
  }
  return s;
}

// A plain primitive's TANGENT per wedge (empty without one).
std::vector<glm::vec4> primitive_tangents(const pm::Primitive& p) {
  std::vector<glm::vec4> out;
  for (const pm::VertexAttribute& a : p.attributes)
    if (a.target < 0 && a.kind == pm::AttributeKind::kTangent && a.components == 4 && a.values.size() == 4 * p.positions.size()) {
      out.resize(p.positions.size());
      std::memcpy(out.data(), a.values.data(), a.values.size() * sizeof(float));
      break;
    }
  return out;
}

// A buffer with `bytes` of `data` (may be null) and a buffer texture over it of `format`.
void texture_buffer(unsigned* buffer, unsigned* texture, GLenum format, const void* data, std::size_t bytes, GLenum usage) {
  glGenBuffers(1, buffer);
  glBindBuffer(GL_TEXTURE_BUFFER, *buffer);
  glBufferData(GL_TEXTURE_BUFFER, GLsizeiptr(bytes), data, usage);
  glGenTextures(1, texture);
  glBindTexture(GL_TEXTURE_BUFFER, *texture);
  glTexBuffer(GL_TEXTURE_BUFFER, format, *buffer);
}

// skin.vert's morph delta slot of a target's attribute: POSITION 0, NORMAL 1, TANGENT 2, else -1.
int morph_slot(const std::string& name) { return name == "POSITION" ? 0 : name == "NORMAL" ? 1 : name == "TANGENT" ? 2 : -1; }

// A morph target delta the shader applies, for `count` wedges.
bool drawn_delta(const pm::VertexAttribute& a, std::size_t count) {
  return a.target >= 0 && morph_slot(a.name) >= 0 && a.components == 3 && a.values.size() == 3 * count;
}

// Where delta `a` starts among the deltas of every target and slot (target after target, `slots`
// per target, `count` wedges each), in RGBA32F texels.
std::size_t delta_first(const pm::VertexAttribute& a, int slots, std::size_t count) {
  return (std::size_t(a.target) * std::size_t(slots) + std::size_t(morph_slot(a.name))) * count;
}

// Wedges [begin, end) of delta `a` as RGBA32F texels.
void pack_delta(const pm::VertexAttribute& a, std::size_t begin, std::size_t end, glm::vec4* out) {
  for (std::size_t i = begin; i < end; ++i)
    out[i - begin] = glm::vec4(a.values[3 * i], a.values[3 * i + 1], a.values[3 * i + 2], 0.0f);
}

}  // namespace

Renderer::~Renderer() {
  if (!ready_) return;
  free_all();
  glDeleteProgram(program_);
  glDeleteBuffers(1, &palette_buffer_);
  glDeleteTextures(1, &palette_texture_);
  glDeleteQueries(1, &query_);
  glDeleteBuffers(1, &line_buffer_);
  glDeleteVertexArrays(1, &line_vao_);
  glDeleteTextures(1, &env_texture_);
}

// The built-in environment's maps (made once per process: a few ms of CPU) as one mipmapped
// RGB16F texture on unit kEnvironment.
bool Renderer::init_environment() {
  static const EnvironmentMaps maps = make_environment();
  glGenTextures(1, &env_texture_);
  glBindTexture(GL_TEXTURE_2D, env_texture_);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  for (std::size_t k = 0; k < maps.levels.size(); ++k)
    glTexImage2D(GL_TEXTURE_2D, GLint(k), GL_RGB16F, std::max(maps.width >> k, 1), std::max(maps.height >> k, 1), 0, GL_RGB, GL_FLOAT,
                 maps.levels[k].data());
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_BASE_LEVEL, 0);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAX_LEVEL, GLint(maps.levels.size()) - 1);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_REPEAT);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  glBindTexture(GL_TEXTURE_2D, 0);
  env_sh_ = maps.sh;
  env_lod_ = float(maps.levels.size() - 1);
  env_bytes_ = maps.bytes();
  return glGetError() == GL_NO_ERROR;
}

bool Renderer::init(const GlContext& context, std::string* error) {
  if (!gladLoadGL(reinterpret_cast<GLADloadfunc>(context.loader()))) {
    if (error) *error = "gladLoadGL failed: no GL 3.3 core entry points through the context";
    return false;
  }
  unsigned vs = compile(GL_VERTEX_SHADER, {kSkinVert}, error);
  if (!vs) return false;
  // mesh.frag calls the material functions of material.glsl; both follow one #version line.
  unsigned fs = compile(GL_FRAGMENT_SHADER, {"#version 330 core\n", kMaterialGlsl, kMeshFrag}, error);
  if (!fs) return false;
  program_ = glCreateProgram();
  glAttachShader(program_, vs);
  glAttachShader(program_, fs);
  glLinkProgram(program_);
  glDeleteShader(vs);
  glDeleteShader(fs);
  int ok = 0;
  glGetProgramiv(program_, GL_LINK_STATUS, &ok);
  if (!ok) {
    char log[2048];
    glGetProgramInfoLog(program_, sizeof log, nullptr, log);
    if (error) *error = std::string("link: ") + log;
    return false;
  }
  u_palette_ = glGetUniformLocation(program_, "u_palette");
  u_skinned_ = glGetUniformLocation(program_, "u_skinned");
  u_model_ = glGetUniformLocation(program_, "u_model");
  u_view_ = glGetUniformLocation(program_, "u_view");
  u_proj_ = glGetUniformLocation(program_, "u_proj");
  u_heat_ = glGetUniformLocation(program_, "u_heat_joint");
  u_mode_ = glGetUniformLocation(program_, "u_mode");
  u_color_ = glGetUniformLocation(program_, "u_color");
  u_face_value_ = glGetUniformLocation(program_, "u_face_value");
  u_face_begin_ = glGetUniformLocation(program_, "u_face_begin");
  u_light_dir_ = glGetUniformLocation(program_, "u_light_dir");
  u_sun_ = glGetUniformLocation(program_, "u_sun");
  u_env_ = glGetUniformLocation(program_, "u_env");
  u_env_lod_ = glGetUniformLocation(program_, "u_env_lod");
  u_env_rot_ = glGetUniformLocation(program_, "u_env_rot");
  u_sh_ = glGetUniformLocation(program_, "u_sh");
  u_exposure_ = glGetUniformLocation(program_, "u_exposure");
  u_tone_map_ = glGetUniformLocation(program_, "u_tone_map");
  u_pulse_ = glGetUniformLocation(program_, "u_pulse");
  u_morph_ = glGetUniformLocation(program_, "u_morph");
  u_morph_count_ = glGetUniformLocation(program_, "u_morph_count");
  u_morph_stride_ = glGetUniformLocation(program_, "u_morph_stride");
  u_morph_slots_ = glGetUniformLocation(program_, "u_morph_slots");
  u_morph_target_ = glGetUniformLocation(program_, "u_morph_target");
  u_morph_weight_ = glGetUniformLocation(program_, "u_morph_weight");
  mu_ = {glGetUniformLocation(program_, "u_base_color"),       glGetUniformLocation(program_, "u_metal_rough"),
         glGetUniformLocation(program_, "u_emissive"),         glGetUniformLocation(program_, "u_normal_scale"),
         glGetUniformLocation(program_, "u_occlusion_strength"), glGetUniformLocation(program_, "u_alpha_mode"),
         glGetUniformLocation(program_, "u_alpha_cutoff"),     glGetUniformLocation(program_, "u_textures"),
         glGetUniformLocation(program_, "u_uv_transform")};
  glUseProgram(program_);
  for (int t = 0; t < 5; ++t) glUniform1i(glGetUniformLocation(program_, kTextureUniforms[t]), kMaterialTextures + t);
  glUseProgram(0);
  texture_buffer(&palette_buffer_, &palette_texture_, GL_RGBA32F, nullptr, 64, GL_STREAM_DRAW);
  glGenQueries(1, &query_);
  glGenVertexArrays(1, &line_vao_);
  glGenBuffers(1, &line_buffer_);
  if (!init_environment()) {
    if (error) *error = "the environment's RGB16F texture was refused";
    return false;
  }
  ready_ = true;
  return true;
}

int Renderer::make_vertices(const std::vector<glm::vec3>& positions, const std::vector<glm::vec3>& normals,
                            const std::vector<pm::JointSet>& joints, const std::vector<pm::WeightSet>& weights,
                            const std::vector<glm::vec2>& uvs, const std::vector<pm::VertexAttribute>& attributes,
                            const std::vector<glm::vec4>& tangents) {
  Vertices v;
  // Morph POSITION, NORMAL and TANGENT deltas (skin.vert's slots 0, 1, 2; as many slots per target
  // as the mesh uses), target by target (a delta the mesh lacks is zeros), as RGBA32F (GL 3.3
  // texture buffers have no RGB32F).
  for (const pm::VertexAttribute& a : attributes)
    if (drawn_delta(a, positions.size())) {
      v.targets = std::max(v.targets, std::size_t(a.target) + 1);
      v.morph_slots = std::max(v.morph_slots, morph_slot(a.name) + 1);
    }
  std::vector<glm::vec4> deltas(v.targets * std::size_t(v.morph_slots) * positions.size(), glm::vec4(0.0f));
  for (const pm::VertexAttribute& a : attributes)
    if (drawn_delta(a, positions.size()))
      pack_delta(a, 0, positions.size(), deltas.data() + delta_first(a, v.morph_slots, positions.size()));
  v.vertex_count = positions.size();
  if (!deltas.empty()) {
    texture_buffer(&v.morph_buffer, &v.morph_texture, GL_RGBA32F, deltas.data(), deltas.size() * sizeof(glm::vec4), GL_DYNAMIC_DRAW);
    v.bytes += deltas.size() * sizeof(glm::vec4);
  }
  auto array = [&](unsigned& buffer, const void* data, std::size_t bytes) {
    glGenBuffers(1, &buffer);
    glBindBuffer(GL_ARRAY_BUFFER, buffer);
    glBufferData(GL_ARRAY_BUFFER, GLsizeiptr(bytes), data, GL_DYNAMIC_DRAW);
    v.bytes += bytes;
  };
  static_assert(sizeof(pm::JointSet) == 2 * pm::kMaxInfluences && sizeof(pm::WeightSet) == 4 * pm::kMaxInfluences);
  array(v.positions, positions.data(), positions.size() * sizeof(glm::vec3));
  if (!normals.empty()) array(v.normals, normals.data(), normals.size() * sizeof(glm::vec3));
  if (!joints.empty()) array(v.joints, joints.data(), joints.size() * sizeof(pm::JointSet));
  if (!weights.empty()) array(v.weights, weights.data(), weights.size() * sizeof(pm::WeightSet));
  if (uvs.size() == positions.size() && !uvs.empty()) array(v.uvs, uvs.data(), uvs.size() * sizeof(glm::vec2));
  if (tangents.size() == positions.size() && !tangents.empty())
    array(v.tangents, tangents.data(), tangents.size() * sizeof(glm::vec4));
  vertices_.push_back(v);
  return int(vertices_.size()) - 1;
}

Renderer::Mesh Renderer::make_mesh(int vertices, const std::vector<uint32_t>& indices, const std::vector<float>& face_values) {
  const Vertices& v = vertices_[std::size_t(vertices)];
  Mesh m;
  m.vertices = vertices;
  glGenVertexArrays(1, &m.vao);
  glBindVertexArray(m.vao);
  // A tightly packed float attribute from `buffer`, when there is one.
  auto floats = [](GLuint buffer, GLuint location, GLint components) {
    if (!buffer) return;
    glBindBuffer(GL_ARRAY_BUFFER, buffer);
    glEnableVertexAttribArray(location);
    glVertexAttribPointer(location, components, GL_FLOAT, GL_FALSE, GLsizei(components * sizeof(float)), nullptr);
  };
  floats(v.positions, 0, 3);
  floats(v.normals, 1, 3);
  glVertexAttrib3f(1, 0, 0, 0);  // no normals: the shader falls back to facet normals
  if (v.joints) {
    // Every JOINTS_n/WEIGHTS_n set (skin.vert's a_joints0..3, a_weights0..3) out of the
    // kMaxInfluences slots of each wedge.
    static_assert(pm::kMaxInfluenceSets == 4);
    const int joint_loc[] = {2, 3, 8, 9}, weight_loc[] = {4, 5, 10, 11};
    for (int set = 0; set < pm::kMaxInfluenceSets; ++set) {
      glBindBuffer(GL_ARRAY_BUFFER, v.joints);
      glEnableVertexAttribArray(GLuint(joint_loc[set]));
      glVertexAttribIPointer(GLuint(joint_loc[set]), 4, GL_UNSIGNED_SHORT, sizeof(pm::JointSet),
                             reinterpret_cast<void*>(std::size_t(8 * set)));
      glBindBuffer(GL_ARRAY_BUFFER, v.weights);
      glEnableVertexAttribArray(GLuint(weight_loc[set]));
      glVertexAttribPointer(GLuint(weight_loc[set]), 4, GL_FLOAT, GL_FALSE, sizeof(pm::WeightSet),
                            reinterpret_cast<void*>(std::size_t(16 * set)));
    }
  }
  floats(v.uvs, 6, 2);
  floats(v.tangents, 7, 4);
  glVertexAttrib4f(7, 0, 0, 0, 0);  // no tangents: the normal map derives a frame
  glGenBuffers(1, &m.indices);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, m.indices);
  glBufferData(GL_ELEMENT_ARRAY_BUFFER, GLsizeiptr(indices.size() * 4), indices.data(), GL_DYNAMIC_DRAW);
  m.index_count = indices.size();
  glBindVertexArray(0);
  std::vector<float> fv = face_values;
  if (fv.empty()) fv.assign(std::max<std::size_t>(1, indices.size() / 3), -1.0f);
  texture_buffer(&m.face_buffer, &m.face_texture, GL_R32F, fv.data(), fv.size() * 4, GL_DYNAMIC_DRAW);
  m.bytes = indices.size() * 4 + fv.size() * 4;
  return m;
}

void Renderer::free_all() {
  for (Instance& in : instances_)
    for (auto* list : {&in.domains, &in.plain})
      for (Mesh& m : *list) {
        unsigned b[] = {m.indices, m.face_buffer};
        glDeleteBuffers(2, b);
        glDeleteTextures(1, &m.face_texture);
        glDeleteVertexArrays(1, &m.vao);
      }
  for (Vertices& v : vertices_) {
    unsigned b[] = {v.positions, v.normals, v.joints, v.weights, v.uvs, v.tangents, v.morph_buffer};
    for (unsigned x : b)
      if (x) glDeleteBuffers(1, &x);
    if (v.morph_texture) glDeleteTextures(1, &v.morph_texture);
  }
  if (!textures_.empty()) glDeleteTextures(GLsizei(textures_.size()), textures_.data());
  instances_.clear();
  vertices_.clear();
  materials_.clear();
  textures_.clear();
  texture_bytes_ = 0;
}

void Renderer::upload_materials(const pm::Scene& scene) {
  pm::SceneMaterials sm = pm::scene_materials(scene);
  TextureSet images(sm.images, 0, kTextureBudgetBytes, images_pending);  // each image decoded once, within the texture budget (textures.h)
  for (pm::Material& m : sm.materials) {
    GpuMaterial g;
    const pm::TextureRef* refs[5] = {&m.base_color_texture, &m.metallic_roughness_texture, &m.normal_texture, &m.occlusion_texture,
                                     &m.emissive_texture};
    for (int k = 0; k < 5; ++k)
      if (refs[k]->present()) g.textures[k] = images.get(refs[k]->image, *refs[k], k == 0 || k == 4, textures_);
    g.m = std::move(m);
    materials_.push_back(std::move(g));
  }
  texture_bytes_ += std::size_t(images.bytes());
}

void Renderer::upload(const std::vector<ViewModel*>& models) {
  free_all();
  if (models.empty()) return;
  upload_materials(models[0]->scene());
  // Vertex buffers of the static PM arrays, shared by every instance that has no Geomorph.
  std::vector<int> shared(models[0]->domains().size(), -1), shared_plain(models[0]->plain_primitives().size(), -1);
  for (ViewModel* model : models) {
    Instance in;
    in.model = model;
    for (std::size_t k = 0; k < model->domains().size(); ++k) {
      const DomainView& d = model->domains()[k];
      int v = -1;
      if (d.morph) {
        const pm::Geomorph& g = *d.morph;
        v = make_vertices(g.positions(), g.normals(), g.joints(), g.weights(), d.pm->uvs, g.morph_deltas(), g.tangents());
        d.morph->clear_dirty();
      } else {
        if (shared[k] < 0)
          shared[k] = make_vertices(d.pm->positions, d.pm->normals, d.pm->joints, d.pm->weights, d.pm->uvs, d.pm->attributes,
                                    pm::wedge_tangents(*d.pm));
        v = shared[k];
      }
      in.domains.push_back(make_mesh(v, d.lod->indices(), d.face_level));
      d.lod->clear_dirty();
    }
    for (std::size_t k = 0; k < model->plain_primitives().size(); ++k) {
      const pm::Primitive& p = model->scene().primitives[std::size_t(model->plain_primitives()[k])];
      if (shared_plain[k] < 0)
        shared_plain[k] = make_vertices(p.positions, p.normals, p.joints, p.weights, p.uvs, p.attributes, primitive_tangents(p));
      in.plain.push_back(make_mesh(shared_plain[k], p.indices, {}));
    }
    instances_.push_back(std::move(in));
  }
}

std::size_t Renderer::instance_bytes(std::size_t i) const {
  std::size_t n = 0;
  for (std::size_t k = 0; k < instances_[i].domains.size(); ++k) {
    const Mesh& m = instances_[i].domains[k];
    n += m.bytes;
    if (instances_[i].model->domains()[k].morph) n += vertices_[std::size_t(m.vertices)].bytes;
  }
  for (const Mesh& m : instances_[i].plain) n += m.bytes;
  return n;
}

std::size_t Renderer::shared_bytes() const {
  std::size_t n = 0;
  std::vector<uint8_t> owned(vertices_.size(), 0);
  for (const Instance& in : instances_)
    for (std::size_t k = 0; k < in.domains.size(); ++k)
      if (in.model->domains()[k].morph) owned[std::size_t(in.domains[k].vertices)] = 1;
  for (std::size_t v = 0; v < vertices_.size(); ++v)
    if (!owned[v]) n += vertices_[v].bytes;
  return n;
}

std::size_t Renderer::gpu_bytes() const {
  std::size_t n = env_bytes_ + texture_bytes_;
  for (const Vertices& v : vertices_) n += v.bytes;
  for (const Instance& in : instances_)
    for (const auto* list : {&in.domains, &in.plain})
      for (const Mesh& m : *list) n += m.bytes;
  return n;
}

void Renderer::sync() {
  for (Instance& in : instances_) {
    for (std::size_t k = 0; k < in.domains.size(); ++k) {
      DomainView& d = in.model->domains()[k];
      Mesh& m = in.domains[k];
      pm::LodState::Range r = d.lod->dirty();
      if (r.begin != r.end) {
        glBindBuffer(GL_COPY_WRITE_BUFFER, m.indices);
        glBufferSubData(GL_COPY_WRITE_BUFFER, GLintptr(r.begin * 4), GLsizeiptr((r.end - r.begin) * 4), d.lod->indices().data() + r.begin);
        d.lod->clear_dirty();
      }
      if (!d.morph) continue;
      pm::LodState::Range w = d.morph->dirty();
      if (w.begin != w.end) {
        const pm::Geomorph& g = *d.morph;
        const Vertices& v = vertices_[std::size_t(m.vertices)];
        auto sub = [&](unsigned buffer, const void* base, std::size_t stride) {
          if (!buffer) return;
          glBindBuffer(GL_COPY_WRITE_BUFFER, buffer);
          glBufferSubData(GL_COPY_WRITE_BUFFER, GLintptr(w.begin * stride), GLsizeiptr((w.end - w.begin) * stride),
                          static_cast<const char*>(base) + w.begin * stride);
        };
        sub(v.positions, g.positions().data(), sizeof(glm::vec3));
        sub(v.normals, g.normals().data(), sizeof(glm::vec3));
        sub(v.tangents, g.tangents().data(), sizeof(glm::vec4));
        sub(v.joints, g.joints().data(), sizeof(pm::JointSet));
        sub(v.weights, g.weights().data(), sizeof(pm::WeightSet));
        if (v.morph_buffer) {  // each delta's dirty wedges, where make_vertices put them
          const std::size_t n = w.end - w.begin;
          morph_staging_.resize(n);
          glBindBuffer(GL_TEXTURE_BUFFER, v.morph_buffer);
          for (const pm::VertexAttribute& a : g.morph_deltas()) {
            if (!drawn_delta(a, v.vertex_count)) continue;
            pack_delta(a, w.begin, w.end, morph_staging_.data());
            const std::size_t first = delta_first(a, v.morph_slots, v.vertex_count) + w.begin;
            glBufferSubData(GL_TEXTURE_BUFFER, GLintptr(first * sizeof(glm::vec4)), GLsizeiptr(n * sizeof(glm::vec4)),
                            morph_staging_.data());
          }
        }
        d.morph->clear_dirty();
      }
    }
  }
}

void Renderer::set_face_values(std::size_t domain, const std::vector<float>& values) {
  glBindBuffer(GL_TEXTURE_BUFFER, instances_.at(0).domains.at(domain).face_buffer);
  glBufferSubData(GL_TEXTURE_BUFFER, 0, GLsizeiptr(values.size() * 4), values.data());
}

// The (up to 8) targets of `v` with a non-zero weight, on texture unit kMorph.
void Renderer::set_morph(const Vertices& v, const std::vector<float>& weights) {
  int targets[8], count = 0;
  float w[8];
  for (std::size_t k = 0; k < weights.size() && k < v.targets && count < 8; ++k)
    if (weights[k] != 0.0f) {
      targets[count] = int(k);
      w[count++] = weights[k];
    }
  glUniform1i(u_morph_count_, count);
  if (count == 0) return;
  glUniform1i(u_morph_stride_, int(v.vertex_count));
  glUniform1i(u_morph_slots_, v.morph_slots);
  glUniform1iv(u_morph_target_, count, targets);
  glUniform1fv(u_morph_weight_, count, w);
  glActiveTexture(GL_TEXTURE0 + kMorph);
  glBindTexture(GL_TEXTURE_BUFFER, v.morph_texture);
  glActiveTexture(GL_TEXTURE0);
}

void Renderer::set_palette(const std::vector<glm::mat4>& joints) {
  glBindBuffer(GL_TEXTURE_BUFFER, palette_buffer_);
  glBufferData(GL_TEXTURE_BUFFER, GLsizeiptr(std::max<std::size_t>(1, joints.size()) * sizeof(glm::mat4)), nullptr, GL_STREAM_DRAW);
  if (!joints.empty()) glBufferSubData(GL_TEXTURE_BUFFER, 0, GLsizeiptr(joints.size() * sizeof(glm::mat4)), joints.data());
}

// Material uniforms and textures; culls back faces of single-sided materials in material mode.
void Renderer::bind_material(int material, bool material_mode) {
  static const pm::Material kDefault;
  const GpuMaterial* g = material >= 0 && material < int(materials_.size()) ? &materials_[std::size_t(material)] : nullptr;
  const pm::Material& m = g ? g->m : kDefault;
  glUniform4fv(mu_.base_color, 1, glm::value_ptr(m.base_color));
  glUniform2f(mu_.metal_rough, m.metallic, m.roughness);
  glUniform3fv(mu_.emissive, 1, glm::value_ptr(m.emissive));
  glUniform1f(mu_.normal_scale, m.normal_scale);
  glUniform1f(mu_.occlusion_strength, m.occlusion_strength);
  glUniform1i(mu_.alpha_mode, int(m.alpha_mode));
  glUniform1f(mu_.alpha_cutoff, m.alpha_cutoff);
  const pm::TextureRef* refs[5] = {&m.base_color_texture, &m.metallic_roughness_texture, &m.normal_texture, &m.occlusion_texture,
                                   &m.emissive_texture};
  int present = 0;
  for (int k = 0; k < 5; ++k) {
    glActiveTexture(GLenum(GL_TEXTURE0 + kMaterialTextures + k));
    unsigned t = g ? g->textures[k] : 0;
    glBindTexture(GL_TEXTURE_2D, t);
    if (t) present |= 1 << k;
  }
  glActiveTexture(GL_TEXTURE0);
  glUniform1i(mu_.textures, present);
  glm::mat3 tr[5];
  for (int k = 0; k < 5; ++k) tr[k] = refs[k]->transform;
  glUniformMatrix3fv(mu_.uv_transform, 5, GL_FALSE, glm::value_ptr(tr[0]));
  if (material_mode && !m.double_sided)
    glEnable(GL_CULL_FACE);
  else
    glDisable(GL_CULL_FACE);
}

// The radius around the camera's target that holds every instance (for the near and far planes).
float Renderer::view_radius(const Camera& camera) const {
  float radius = 0;
  for (const Instance& in : instances_)
    radius = std::max(radius, glm::length(in.model->center() + in.model->offset() - camera.target) + in.model->radius());
  return radius;
}

glm::ivec4 Renderer::viewport(const DrawOptions& o, int width, int height) const {
  glm::ivec4 vp = o.viewport.z > 0 ? o.viewport : glm::ivec4(0, 0, width, height);
  glViewport(vp.x, vp.y, vp.z, vp.w);
  return vp;
}

void Renderer::set_camera(const Camera& camera, glm::ivec4 vp, float radius) {
  glm::mat4 view = camera.view(), proj = camera.proj(float(vp.z) / float(std::max(1, vp.w)), radius);
  glUniformMatrix4fv(u_view_, 1, GL_FALSE, glm::value_ptr(view));
  glUniformMatrix4fv(u_proj_, 1, GL_FALSE, glm::value_ptr(proj));
}

// The environment turned by its yaw about world up: the sun in view space, the sky's rotation
// from view space, its irradiance and maps; the exposure and tone map.
void Renderer::set_environment(const glm::mat4& view, const DrawOptions& o) {
  const glm::mat3 turn = glm::mat3(glm::rotate(glm::mat4(1), o.environment_yaw, glm::vec3(0, 1, 0)));
  const glm::vec3 sun = glm::normalize(glm::mat3(view) * (turn * sun_direction()));
  glUniform3fv(u_light_dir_, 1, glm::value_ptr(sun));
  glUniform3fv(u_sun_, 1, glm::value_ptr(sun_irradiance()));
  const glm::mat3 env_from_view = glm::transpose(turn) * glm::transpose(glm::mat3(view));
  glUniformMatrix3fv(u_env_rot_, 1, GL_FALSE, glm::value_ptr(env_from_view));
  glUniform3fv(u_sh_, 9, glm::value_ptr(env_sh_[0]));
  glUniform1f(u_env_lod_, env_lod_);
  glUniform1f(u_exposure_, std::exp2(o.exposure));
  glUniform1i(u_tone_map_, int(o.tone_map));
  glUniform1i(u_env_, kEnvironment);
  glActiveTexture(GL_TEXTURE0 + kEnvironment);
  glBindTexture(GL_TEXTURE_2D, env_texture_);
  glActiveTexture(GL_TEXTURE0);
}

// 21 x 21 lines, depth-tested, not writing depth, blended.
void Renderer::draw_grid(const DrawOptions& o) {
  const float step = o.grid.w;
  std::vector<glm::vec3> lines;
  for (int i = -10; i <= 10; ++i) {
    const float a = float(i) * step, e = 10.0f * step;
    lines.push_back(glm::vec3(o.grid.x + a, o.grid.y, o.grid.z - e));
    lines.push_back(glm::vec3(o.grid.x + a, o.grid.y, o.grid.z + e));
    lines.push_back(glm::vec3(o.grid.x - e, o.grid.y, o.grid.z + a));
    lines.push_back(glm::vec3(o.grid.x + e, o.grid.y, o.grid.z + a));
  }
  glEnable(GL_BLEND);
  glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
  glDepthMask(GL_FALSE);
  glUniformMatrix4fv(u_model_, 1, GL_FALSE, glm::value_ptr(glm::mat4(1)));
  glUniform1i(u_skinned_, 0);
  glUniform1i(u_morph_count_, 0);
  glUniform1i(u_mode_, 5);
  glUniform4f(u_color_, 0.62f, 0.64f, 0.7f, 0.45f);
  glBindVertexArray(line_vao_);
  glBindBuffer(GL_ARRAY_BUFFER, line_buffer_);
  glBufferData(GL_ARRAY_BUFFER, GLsizeiptr(lines.size() * sizeof(glm::vec3)), lines.data(), GL_STREAM_DRAW);
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, sizeof(glm::vec3), nullptr);
  glDrawArrays(GL_LINES, 0, GLsizei(lines.size()));
  ++stats_.draw_calls;
  glDepthMask(GL_TRUE);
  glDisable(GL_BLEND);
}

double Renderer::draw(const Camera& camera, const DrawOptions& o, int width, int height) {
  stats_ = DrawStats{};
  glm::ivec4 vp = viewport(o, width, height);
  if (o.clear) {
    glEnable(GL_SCISSOR_TEST);
    glScissor(vp.x, vp.y, vp.z, vp.w);
    glClearColor(o.background.r, o.background.g, o.background.b, o.background.a);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    glDisable(GL_SCISSOR_TEST);
  }
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glDisable(GL_CULL_FACE);
  glBeginQuery(GL_TIME_ELAPSED, query_);
  glUseProgram(program_);
  set_camera(camera, vp, view_radius(camera));
  const glm::mat4 view = camera.view();
  set_environment(view, o);
  glUniform1f(u_pulse_, 0.5f + 0.5f * std::sin(2.0f * 3.14159265f * 1.5f * o.time));
  glUniform1i(u_palette_, kPalette);
  glUniform1i(u_face_value_, kFaceValues);
  glUniform1i(u_morph_, kMorph);
  glUniform1i(u_heat_, o.heat_joint);
  const bool material_mode = o.shading == Shading::kMaterial;
  // Opaque and masked primitives first, then blended ones without depth writes.
  // Every draw of the frame; blended ones (material mode) go last.
  struct Item {
    const Mesh* mesh;
    const ViewModel* model;
    const pm::Primitive* prim;
    int skin, instance;
    std::size_t first_face, faces;
    bool blended;
    float depth;  // view-space z of the primitive's anchor (more negative: farther)
  };
  std::vector<Item> items;
  for (std::size_t i = 0; i < instances_.size(); ++i) {
    const Instance& in = instances_[i];
    const ViewModel& model = *in.model;
    const pm::Scene& s = model.scene();
    auto add = [&](const Mesh& m, const pm::Primitive& sp, int skin, std::size_t first_face, std::size_t faces) {
      if (faces == 0) return;
      bool blended = material_mode && sp.material >= 0 && sp.material < int(materials_.size()) &&
                     materials_[std::size_t(sp.material)].m.alpha_mode == pm::AlphaMode::kBlend;
      glm::vec3 anchor = model.offset() + (skin < 0 && sp.node >= 0 ? glm::vec3(model.node_globals()[std::size_t(sp.node)][3]) : model.center());
      items.push_back(Item{&m, &model, &sp, skin, int(i), first_face, faces, blended, (view * glm::vec4(anchor, 1)).z});
    };
    for (std::size_t k = 0; k < model.domains().size(); ++k) {
      const DomainView& d = model.domains()[k];
      for (std::size_t p = 0; p < d.pm->primitives.size(); ++p)
        if (d.scene_primitive[p] >= 0)
          add(in.domains[k], s.primitives[std::size_t(d.scene_primitive[p])], d.pm->skin, d.pm->primitives[p].face_begin,
              d.lod->active_faces(p));
    }
    for (std::size_t k = 0; k < in.plain.size(); ++k) {
      const pm::Primitive& sp = s.primitives[std::size_t(model.plain_primitives()[k])];
      add(in.plain[k], sp, sp.skin, 0, sp.indices.size() / 3);
    }
  }
  // Opaque near to far (the depth test then rejects hidden fragments before shading them: a crowd's
  // figures hide each other), blended far to near.
  std::stable_sort(items.begin(), items.end(), [](const Item& a, const Item& b) {
    return a.blended != b.blended ? !a.blended : a.blended ? a.depth < b.depth : a.depth > b.depth;
  });
  // blend_pass: -1 every item, 0 the opaque and masked ones, 1 the blended ones.
  auto pass = [&](int mode, glm::vec4 color, int blend_pass) {
    glUniform1i(u_mode_, mode);
    glUniform4fv(u_color_, 1, glm::value_ptr(color));
    std::pair<const ViewModel*, int> palette{nullptr, -1};
    for (const Item& it : items) {
      if (blend_pass >= 0 && int(it.blended) != blend_pass) continue;
      if (mode >= 7 && it.instance > 0) continue;  // the highlight is the first model's
      if (it.skin >= 0 && palette != std::make_pair(it.model, it.skin)) {
        set_palette(it.model->palette(it.skin));
        palette = {it.model, it.skin};
      }
      glm::mat4 node = it.prim->node >= 0 ? it.model->node_globals()[std::size_t(it.prim->node)] : glm::mat4(1);
      glm::mat4 mm = glm::translate(glm::mat4(1), it.model->offset()) * (it.skin >= 0 ? glm::mat4(1) : node);
      glUniform1i(u_skinned_, it.skin >= 0 ? 1 : 0);
      glUniformMatrix4fv(u_model_, 1, GL_FALSE, glm::value_ptr(mm));
      glUniform1i(u_face_begin_, int(it.first_face));
      bind_material(it.prim->material, material_mode);
      set_morph(vertices_[std::size_t(it.mesh->vertices)], it.model->morph_weights(it.prim->node));
      glActiveTexture(GL_TEXTURE0 + kFaceValues);
      glBindTexture(GL_TEXTURE_BUFFER, it.mesh->face_texture);
      glActiveTexture(GL_TEXTURE0 + kPalette);
      glBindTexture(GL_TEXTURE_BUFFER, palette_texture_);
      glBindVertexArray(it.mesh->vao);
      glDrawElements(GL_TRIANGLES, GLsizei(3 * it.faces), GL_UNSIGNED_INT, reinterpret_cast<void*>(3 * 4 * it.first_face));
      ++stats_.draw_calls;
    }
  };
  for (const Item& it : items) stats_.triangles += it.faces;
  if (o.wireframe) {
    glEnable(GL_POLYGON_OFFSET_FILL);
    glPolygonOffset(1.0f, 1.0f);
  }
  pass(int(o.shading), o.color, material_mode ? 0 : -1);
  if (material_mode) {
    glEnable(GL_BLEND);
    glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
    glDepthMask(GL_FALSE);
    pass(int(o.shading), o.color, 1);
    glDepthMask(GL_TRUE);
    glDisable(GL_BLEND);
  }
  if (o.grid.w > 0) draw_grid(o);
  if (o.highlight) {  // over the surface just drawn: faintly through anything, fully where seen, outlined
    glEnable(GL_BLEND);
    glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
    glDepthMask(GL_FALSE);
    glDisable(GL_DEPTH_TEST);
    pass(7, glm::vec4(1, 1, 1, 0.3f), -1);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LEQUAL);
    pass(7, glm::vec4(1), -1);
    glDisable(GL_DEPTH_TEST);
    glPolygonMode(GL_FRONT_AND_BACK, GL_LINE);
    pass(8, glm::vec4(1), -1);
    glPolygonMode(GL_FRONT_AND_BACK, GL_FILL);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glDepthMask(GL_TRUE);
    glDisable(GL_BLEND);
  }
  if (o.wireframe) {
    glDisable(GL_POLYGON_OFFSET_FILL);
    glPolygonMode(GL_FRONT_AND_BACK, GL_LINE);
    pass(5, glm::vec4(0.05f, 0.05f, 0.05f, 1.0f), -1);
    glPolygonMode(GL_FRONT_AND_BACK, GL_FILL);
  }
  glDisable(GL_CULL_FACE);  // bind_material may have left it on (each draw sets it for itself)
  glBindVertexArray(0);
  glEndQuery(GL_TIME_ELAPSED);
  GLuint64 ns = 0;
  glGetQueryObjectui64v(query_, GL_QUERY_RESULT, &ns);
  return double(ns) * 1e-6;
}

void Renderer::draw_lines(const Camera& camera, const std::vector<glm::vec3>& points, glm::vec4 color, const DrawOptions& o,
                          int width, int height) {
  if (points.empty() || instances_.empty()) return;
  glm::ivec4 vp = viewport(o, width, height);
  glDisable(GL_DEPTH_TEST);
  glUseProgram(program_);
  set_camera(camera, vp, view_radius(camera));  // the models' near and far planes: lines on any instance show
  glUniformMatrix4fv(u_model_, 1, GL_FALSE, glm::value_ptr(glm::mat4(1)));
  glUniform1i(u_skinned_, 0);
  glUniform1i(u_morph_count_, 0);
  glUniform1i(u_mode_, 5);
  glUniform4fv(u_color_, 1, glm::value_ptr(color));
  glBindVertexArray(line_vao_);
  glBindBuffer(GL_ARRAY_BUFFER, line_buffer_);
  glBufferData(GL_ARRAY_BUFFER, GLsizeiptr(points.size() * sizeof(glm::vec3)), points.data(), GL_STREAM_DRAW);
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, sizeof(glm::vec3), nullptr);
  glDrawArrays(GL_LINES, 0, GLsizei(points.size()));
  glBindVertexArray(0);
  glEnable(GL_DEPTH_TEST);
}

void Renderer::finish() const { glFinish(); }

std::vector<uint8_t> Renderer::read_pixels(int width, int height, int x, int y) const {
  std::vector<uint8_t> px(std::size_t(width) * std::size_t(height) * 4);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(x, y, width, height, GL_RGBA, GL_UNSIGNED_BYTE, px.data());
  const std::size_t row = std::size_t(width) * 4;
  for (int y = 0; y < height / 2; ++y) std::swap_ranges(px.begin() + y * row, px.begin() + (y + 1) * row, px.end() - (y + 1) * row);
  return px;
}

std::vector<uint32_t> Renderer::read_indices(std::size_t domain) const {
  const Mesh& m = instances_.at(0).domains.at(domain);
  std::vector<uint32_t> out(m.index_count);
  glBindBuffer(GL_COPY_READ_BUFFER, m.indices);
  glGetBufferSubData(GL_COPY_READ_BUFFER, 0, GLsizeiptr(out.size() * 4), out.data());
  return out;
}

}  // namespace pmview
