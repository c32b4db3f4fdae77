#include "renderer.h"

#include <glad/gl.h>

#include <algorithm>
#include <cmath>

#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/type_ptr.hpp>

#include "pmview_shaders.h"

namespace pmview {

glm::vec3 Camera::eye() const {
  return target + distance * glm::vec3(std::cos(pitch) * std::sin(yaw), std::sin(pitch), std::cos(pitch) * std::cos(yaw));
}
glm::mat4 Camera::view() const { return glm::lookAt(eye(), target, glm::vec3(0, 1, 0)); }
glm::mat4 Camera::proj(float aspect, float radius) const {
  // A sphere of 2 radii around the target (the model moves when animated) sits inside [near, far].
  float near = std::max(distance - 2.0f * radius, 1e-3f * distance);
  float far = distance + 2.0f * radius;
  return glm::perspective(fovy, aspect, near, far);
}

namespace {

unsigned compile(GLenum type, const char* src, std::string* error) {
  unsigned s = glCreateShader(type);
  glShaderSource(s, 1, &src, nullptr);
  glCompileShader(s);
  int ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[2048];
    glGetShaderInfoLog(s, sizeof log, nullptr, log);
    if (error) *error = std::string(type == GL_VERTEX_SHADER ? "skin.vert: " : "mesh.frag: ") + log;
    glDeleteShader(s);
    return 0;
  }
  return s;
}

}  // namespace

Renderer::~Renderer() {
  if (!ready_) return;
  for (Mesh& m : domain_meshes_) free_mesh(m);
  for (Mesh& m : plain_meshes_) free_mesh(m);
  glDeleteProgram(program_);
  glDeleteBuffers(1, &palette_buffer_);
  glDeleteTextures(1, &palette_texture_);
  glDeleteQueries(1, &query_);
}

bool Renderer::init(const GlContext& context, std::string* error) {
  if (!gladLoadGL(reinterpret_cast<GLADloadfunc>(context.loader()))) {
    if (error) *error = "gladLoadGL failed: no GL 3.3 core entry points through the context";
    return false;
  }
  unsigned vs = compile(GL_VERTEX_SHADER, kSkinVert, error);
  if (!vs) return false;
  unsigned fs = compile(GL_FRAGMENT_SHADER, kMeshFrag, error);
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
  u_morph_ = glGetUniformLocation(program_, "u_morph");
  u_morph_count_ = glGetUniformLocation(program_, "u_morph_count");
  u_morph_stride_ = glGetUniformLocation(program_, "u_morph_stride");
  u_morph_target_ = glGetUniformLocation(program_, "u_morph_target");
  u_morph_weight_ = glGetUniformLocation(program_, "u_morph_weight");
  glGenBuffers(1, &palette_buffer_);
  glBindBuffer(GL_TEXTURE_BUFFER, palette_buffer_);
  glBufferData(GL_TEXTURE_BUFFER, 64, nullptr, GL_STREAM_DRAW);
  glGenTextures(1, &palette_texture_);
  glBindTexture(GL_TEXTURE_BUFFER, palette_texture_);
  glTexBuffer(GL_TEXTURE_BUFFER, GL_RGBA32F, palette_buffer_);
  glGenQueries(1, &query_);
  ready_ = true;
  return true;
}

Renderer::Mesh Renderer::make_mesh(const std::vector<glm::vec3>& positions, const std::vector<glm::vec3>& normals,
                                   const std::vector<pm::JointSet>& joints, const std::vector<pm::WeightSet>& weights,
                                   const std::vector<uint32_t>& indices, const std::vector<float>& face_values,
                                   const std::vector<pm::VertexAttribute>& attributes) {
  Mesh m;
  // Morph POSITION deltas, target by target (a target the mesh lacks is zeros), as RGBA32F (GL 3.3
  // texture buffers have no RGB32F).
  std::vector<glm::vec4> deltas;
  for (const pm::VertexAttribute& a : attributes) {
    if (a.target < 0 || a.name != "POSITION" || a.components != 3 || a.values.size() != 3 * positions.size()) continue;
    m.targets = std::max(m.targets, std::size_t(a.target) + 1);
    deltas.resize(m.targets * positions.size(), glm::vec4(0.0f));
    for (std::size_t v = 0; v < positions.size(); ++v)
      deltas[std::size_t(a.target) * positions.size() + v] = glm::vec4(a.values[3 * v], a.values[3 * v + 1], a.values[3 * v + 2], 0.0f);
  }
  m.vertex_count = positions.size();
  if (!deltas.empty()) {
    glGenBuffers(1, &m.morph_buffer);
    glBindBuffer(GL_TEXTURE_BUFFER, m.morph_buffer);
    glBufferData(GL_TEXTURE_BUFFER, GLsizeiptr(deltas.size() * sizeof(glm::vec4)), deltas.data(), GL_STATIC_DRAW);
    glGenTextures(1, &m.morph_texture);
    glBindTexture(GL_TEXTURE_BUFFER, m.morph_texture);
    glTexBuffer(GL_TEXTURE_BUFFER, GL_RGBA32F, m.morph_buffer);
  }
  glGenVertexArrays(1, &m.vao);
  glBindVertexArray(m.vao);
  auto array = [](unsigned& buffer, const void* data, std::size_t bytes) {
    glGenBuffers(1, &buffer);
    glBindBuffer(GL_ARRAY_BUFFER, buffer);
    glBufferData(GL_ARRAY_BUFFER, GLsizeiptr(bytes), data, GL_DYNAMIC_DRAW);
  };
  array(m.positions, positions.data(), positions.size() * sizeof(glm::vec3));
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, sizeof(glm::vec3), nullptr);
  if (!normals.empty()) {
    array(m.normals, normals.data(), normals.size() * sizeof(glm::vec3));
    glEnableVertexAttribArray(1);
    glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, sizeof(glm::vec3), nullptr);
  }
  glVertexAttrib3f(1, 0, 0, 0);  // no normals: the shader falls back to facet normals
  if (!joints.empty()) {
    static_assert(sizeof(pm::JointSet) == 16 && sizeof(pm::WeightSet) == 32);
    array(m.joints, joints.data(), joints.size() * sizeof(pm::JointSet));
    glEnableVertexAttribArray(2);
    glVertexAttribIPointer(2, 4, GL_UNSIGNED_SHORT, 16, nullptr);
    glEnableVertexAttribArray(3);
    glVertexAttribIPointer(3, 4, GL_UNSIGNED_SHORT, 16, reinterpret_cast<void*>(8));
    array(m.weights, weights.data(), weights.size() * sizeof(pm::WeightSet));
    glEnableVertexAttribArray(4);
    glVertexAttribPointer(4, 4, GL_FLOAT, GL_FALSE, 32, nullptr);
    glEnableVertexAttribArray(5);
    glVertexAttribPointer(5, 4, GL_FLOAT, GL_FALSE, 32, reinterpret_cast<void*>(16));
  }
  glGenBuffers(1, &m.indices);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, m.indices);
  glBufferData(GL_ELEMENT_ARRAY_BUFFER, GLsizeiptr(indices.size() * 4), indices.data(), GL_DYNAMIC_DRAW);
  m.index_count = indices.size();
  glBindVertexArray(0);
  glGenBuffers(1, &m.face_buffer);
  glBindBuffer(GL_TEXTURE_BUFFER, m.face_buffer);
  std::vector<float> fv = face_values;
  if (fv.empty()) fv.assign(std::max<std::size_t>(1, indices.size() / 3), -1.0f);
  glBufferData(GL_TEXTURE_BUFFER, GLsizeiptr(fv.size() * 4), fv.data(), GL_DYNAMIC_DRAW);
  glGenTextures(1, &m.face_texture);
  glBindTexture(GL_TEXTURE_BUFFER, m.face_texture);
  glTexBuffer(GL_TEXTURE_BUFFER, GL_R32F, m.face_buffer);
  return m;
}

void Renderer::free_mesh(Mesh& m) {
  unsigned b[] = {m.positions, m.normals, m.joints, m.weights, m.indices, m.face_buffer, m.morph_buffer};
  for (unsigned x : b)
    if (x) glDeleteBuffers(1, &x);
  glDeleteTextures(1, &m.face_texture);
  if (m.morph_texture) glDeleteTextures(1, &m.morph_texture);
  glDeleteVertexArrays(1, &m.vao);
  m = Mesh{};
}

void Renderer::upload(const ViewModel& model) {
  for (Mesh& m : domain_meshes_) free_mesh(m);
  for (Mesh& m : plain_meshes_) free_mesh(m);
  domain_meshes_.clear();
  plain_meshes_.clear();
  for (const DomainView& d : model.domains()) {
    const pm::Geomorph& g = *d.morph;
    domain_meshes_.push_back(
        make_mesh(g.positions(), g.normals(), g.joints(), g.weights(), d.lod->indices(), d.face_level, d.pm->attributes));
    d.lod->clear_dirty();
    d.morph->clear_dirty();
  }
  for (int i : model.plain_primitives()) {
    const pm::Primitive& p = model.scene().primitives[std::size_t(i)];
    plain_meshes_.push_back(make_mesh(p.positions, p.normals, p.joints, p.weights, p.indices, {}, p.attributes));
  }
}

void Renderer::sync(ViewModel& model) {
  for (std::size_t k = 0; k < model.domains().size(); ++k) {
    DomainView& d = model.domains()[k];
    Mesh& m = domain_meshes_[k];
    pm::LodState::Range r = d.lod->dirty();
    if (r.begin != r.end) {
      glBindBuffer(GL_COPY_WRITE_BUFFER, m.indices);
      glBufferSubData(GL_COPY_WRITE_BUFFER, GLintptr(r.begin * 4), GLsizeiptr((r.end - r.begin) * 4), d.lod->indices().data() + r.begin);
      d.lod->clear_dirty();
    }
    pm::LodState::Range w = d.morph->dirty();
    if (w.begin != w.end) {
      const pm::Geomorph& g = *d.morph;
      auto sub = [&](unsigned buffer, const void* base, std::size_t stride) {
        if (!buffer) return;
        glBindBuffer(GL_COPY_WRITE_BUFFER, buffer);
        glBufferSubData(GL_COPY_WRITE_BUFFER, GLintptr(w.begin * stride), GLsizeiptr((w.end - w.begin) * stride),
                        static_cast<const char*>(base) + w.begin * stride);
      };
      sub(m.positions, g.positions().data(), sizeof(glm::vec3));
      sub(m.normals, g.normals().data(), sizeof(glm::vec3));
      sub(m.joints, g.joints().data(), sizeof(pm::JointSet));
      sub(m.weights, g.weights().data(), sizeof(pm::WeightSet));
      d.morph->clear_dirty();
    }
  }
}

void Renderer::set_face_values(std::size_t domain, const std::vector<float>& values) {
  glBindBuffer(GL_TEXTURE_BUFFER, domain_meshes_[domain].face_buffer);
  glBufferSubData(GL_TEXTURE_BUFFER, 0, GLsizeiptr(values.size() * 4), values.data());
}

// The (up to 8) targets of `m` with a non-zero weight, on texture unit 2.
void Renderer::set_morph(const Mesh& m, const std::vector<float>& weights) {
  int targets[8], count = 0;
  float w[8];
  for (std::size_t k = 0; k < weights.size() && k < m.targets && count < 8; ++k)
    if (weights[k] != 0.0f) {
      targets[count] = int(k);
      w[count++] = weights[k];
    }
  glUniform1i(u_morph_count_, count);
  if (count == 0) return;
  glUniform1i(u_morph_stride_, int(m.vertex_count));
  glUniform1iv(u_morph_target_, count, targets);
  glUniform1fv(u_morph_weight_, count, w);
  glActiveTexture(GL_TEXTURE2);
  glBindTexture(GL_TEXTURE_BUFFER, m.morph_texture);
  glActiveTexture(GL_TEXTURE0);
}

void Renderer::set_palette(const std::vector<glm::mat4>& joints) {
  glBindBuffer(GL_TEXTURE_BUFFER, palette_buffer_);
  glBufferData(GL_TEXTURE_BUFFER, GLsizeiptr(std::max<std::size_t>(1, joints.size()) * sizeof(glm::mat4)), nullptr, GL_STREAM_DRAW);
  if (!joints.empty()) glBufferSubData(GL_TEXTURE_BUFFER, 0, GLsizeiptr(joints.size() * sizeof(glm::mat4)), joints.data());
}

double Renderer::draw(const ViewModel& model, const Camera& camera, const DrawOptions& o, int width, int height) {
  glViewport(0, 0, width, height);
  glClearColor(o.background.r, o.background.g, o.background.b, o.background.a);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glDisable(GL_CULL_FACE);
  glBeginQuery(GL_TIME_ELAPSED, query_);
  glUseProgram(program_);
  glm::mat4 view = camera.view(), proj = camera.proj(float(width) / float(std::max(1, height)), model.radius());
  glUniformMatrix4fv(u_view_, 1, GL_FALSE, glm::value_ptr(view));
  glUniformMatrix4fv(u_proj_, 1, GL_FALSE, glm::value_ptr(proj));
  glUniform1i(u_palette_, 0);
  glUniform1i(u_face_value_, 1);
  glUniform1i(u_morph_, 2);
  glUniform1i(u_heat_, o.heat_joint);
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_BUFFER, palette_texture_);
  const pm::Scene& s = model.scene();
  auto pass = [&](int mode, glm::vec4 color) {
    glUniform1i(u_mode_, mode);
    glUniform4fv(u_color_, 1, glm::value_ptr(color));
    auto draw_range = [&](const Mesh& m, const pm::Primitive& sp, std::size_t first_face, std::size_t faces) {
      glm::mat4 node = sp.node >= 0 ? model.node_globals()[std::size_t(sp.node)] : glm::mat4(1);
      if (sp.skin >= 0) set_palette(model.palette(sp.skin));
      glUniform1i(u_skinned_, sp.skin >= 0 ? 1 : 0);
      glm::mat4 mm = sp.skin >= 0 ? glm::mat4(1) : node;
      glUniformMatrix4fv(u_model_, 1, GL_FALSE, glm::value_ptr(mm));
      glUniform1i(u_face_begin_, int(first_face));
      set_morph(m, model.morph_weights(sp.node));
      glActiveTexture(GL_TEXTURE1);
      glBindTexture(GL_TEXTURE_BUFFER, m.face_texture);
      glActiveTexture(GL_TEXTURE0);
      glBindVertexArray(m.vao);
      glDrawElements(GL_TRIANGLES, GLsizei(3 * faces), GL_UNSIGNED_INT, reinterpret_cast<void*>(3 * 4 * first_face));
    };
    for (std::size_t k = 0; k < model.domains().size(); ++k) {
      const DomainView& d = model.domains()[k];
      for (std::size_t p = 0; p < d.pm->primitives.size(); ++p) {
        if (d.scene_primitive[p] < 0) continue;
        pm::Primitive sp = pm::Primitive{};
        const pm::Primitive& src = s.primitives[std::size_t(d.scene_primitive[p])];
        sp.skin = d.pm->skin;
        sp.node = src.node;
        draw_range(domain_meshes_[k], sp, d.pm->primitives[p].face_begin, d.lod->active_faces(p));
      }
    }
    for (std::size_t k = 0; k < plain_meshes_.size(); ++k) {
      const pm::Primitive& sp = s.primitives[std::size_t(model.plain_primitives()[k])];
      draw_range(plain_meshes_[k], sp, 0, sp.indices.size() / 3);
    }
  };
  if (o.wireframe) {
    glEnable(GL_POLYGON_OFFSET_FILL);
    glPolygonOffset(1.0f, 1.0f);
  }
  pass(int(o.shading), o.color);
  if (o.wireframe) {
    glDisable(GL_POLYGON_OFFSET_FILL);
    glPolygonMode(GL_FRONT_AND_BACK, GL_LINE);
    pass(5, glm::vec4(0.05f, 0.05f, 0.05f, 1.0f));
    glPolygonMode(GL_FRONT_AND_BACK, GL_FILL);
  }
  glBindVertexArray(0);
  glEndQuery(GL_TIME_ELAPSED);
  GLuint64 ns = 0;
  glGetQueryObjectui64v(query_, GL_QUERY_RESULT, &ns);
  return double(ns) * 1e-6;
}

void Renderer::finish() const { glFinish(); }

std::vector<uint8_t> Renderer::read_pixels(int width, int height) const {
  std::vector<uint8_t> px(std::size_t(width) * std::size_t(height) * 4);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, width, height, GL_RGBA, GL_UNSIGNED_BYTE, px.data());
  const std::size_t row = std::size_t(width) * 4;
  for (int y = 0; y < height / 2; ++y) std::swap_ranges(px.begin() + y * row, px.begin() + (y + 1) * row, px.end() - (y + 1) * row);
  return px;
}

std::vector<uint32_t> Renderer::read_indices(std::size_t domain) const {
  const Mesh& m = domain_meshes_[domain];
  std::vector<uint32_t> out(m.index_count);
  glBindBuffer(GL_COPY_READ_BUFFER, m.indices);
  glGetBufferSubData(GL_COPY_READ_BUFFER, 0, GLsizeiptr(out.size() * 4), out.data());
  return out;
}

}  // namespace pmview
