#include "app.h"

#include <stb_image_write.h>

#include <chrono>
#include <filesystem>
#include <thread>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "overlays.h"
#include "stream_model.h"
#include "pm/container.h"
#include "pm/gltf_import.h"

namespace pmview {

bool Options::streaming() const { return stream_rate > 0 || is_url(file); }

std::string usage() {
  return R"(pmview: continuous-LOD viewer for skelpm containers (skinned progressive meshes)
Usage: pmview [options] FILE.glb
       pmview [options] http://HOST:PORT/FILE.glb   (streamed as it arrives, HTTP/1.1 GET)
  --headless            render off-screen through OSMesa (no window system)
  --frames N            frames to render headless (default 120, 30 per second of animation)
  --distance A[:B]      camera distance in radii of the bounding sphere over the clip's frames
                        (sampled; the rest pose without a clip), from its centre, swept A to B
                        (default 3)
  --orbit               headless: the camera circles the model once over the frames
  --lod MODE            auto | full | level:K | tris:N | chain:F1,F2,.. (default auto; chain: what a
                        discrete chain of those triangle fractions, pmbuild --lods, draws at tau)
  --tau PX              auto LOD pixel budget for the omitted error (default 1)
  --geomorph S          blend time in seconds, 0 = off (default 0.3)
  --size WxH            framebuffer / window size, and the size of every shot (default 1280x720)
  --instances N         a crowd: N animated copies on a grid 2.5 radii apart, each its own LOD,
                        seen from above at 33 degrees; --distance is then in radii of the crowd
  --clip NAME           animation clip, any case (default the first; "none" = rest pose)
  --list-clips          print the file's clips and quit (a URL: read until its clips are in)
  --capture FILE.csv    headless: per frame time, distance_radii (as --distance), distance_world,
                        level (the target level), triangles (drawn), vsplits, lod_ms, draw_ms (GL
                        timer query), draw_wall_ms (submit to glFinish), morphing (1 while a
                        geomorph is in flight: triangles then lags level, reaching it within
                        --geomorph seconds; with --instances, the instances morphing), bytes
                        (received by that frame when streaming, else the file's size)
  --screenshot FILE.png headless: the last frame (with --every N: FILE may hold %d, every Nth frame
                        and the last)
  --every N
  --wireframe           wireframe overlay
  --shading MODE        material | shaded | facets | silhouette | levels | heat (default material)
  --exposure EV         material shading: exposure in stops (default 0)
  --tonemap MODE        neutral (Khronos PBR Neutral) | aces | none (default neutral)
  --grid                a ground grid under the model
  --window-shot FILE    window: after --frames frames write the 3D view (--size, the panel hidden)
                        to FILE.png and quit
  --stream BYTES_PER_S  read FILE as if it arrived at that rate and draw from the first complete
                        level on, refining as the rest arrives (a streamable container, pmbuild
                        --streamable; any other file shows once it arrived whole); with a URL:
                        a cap on its rate. Headless: the stream runs by the frame clock (1/30 s per
                        frame) and, without --frames, until the stream ended; the capture's bytes
                        column is what had arrived by each frame
  --stream-timeout S    a URL: no byte for S seconds ends the stream, the last level stays
                        (default 10)
  --fullscreen          window: full screen on the primary monitor (F11 toggles)
  --mouse SCHEME        window: skelpm (left orbit, middle pan, right dolly) | three (three.js,
                        Khronos Sample Viewer, Babylon: left orbit, right pan, middle dolly);
                        default skelpm, the panel switches it
  -h, --help            this text
Material shading lights the model with a built-in environment (a sky and ground gradient, its
  diffuse light as spherical harmonics, its specular prefiltered for 6 roughnesses) and a sun.
Window controls: left drag orbit, middle drag pan, right drag / wheel dolly (--mouse three: right
  drag pan), F frame the model (twice, or Home: the home view's angles too), space pause,
  [ ] clip, - + speed, L cycle LOD mode (auto/level/full), G geomorph, W wireframe,
  C colour by vanishing level, M cycle colouring, K skeleton, B A/B split with the original,
  D difference overlay, , . one collapse / split (fixed level), N highlight the next collapse,
  Z frame the next collapse, R ground grid, E exposure up (shift E down), F11 full screen,
  P screenshot (pmview-NNN.png in the working folder), H hide the panel,
  Esc quit. Drop a .glb/.gltf on the window to open it.
)";
}

namespace {
bool parse_int(const std::string& s, long long* v) {
  try {
    std::size_t n = 0;
    *v = std::stoll(s, &n);
    return n == s.size();
  } catch (...) {
    return false;
  }
}
bool parse_float(const std::string& s, float* v) {
  try {
    std::size_t n = 0;
    *v = std::stof(s, &n);
    return n == s.size() && std::isfinite(*v);
  } catch (...) {
    return false;
  }
}
}  // namespace

bool parse_options(int argc, char** argv, Options* o, bool* help, std::string* error) {
  *help = false;
  auto fail = [&](const std::string& m) {
    *error = m;
    return false;
  };
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto value = [&](std::string* v) {
      if (i + 1 >= argc) return false;
      *v = argv[++i];
      return true;
    };
    std::string v;
    long long n = 0;
    if (a == "-h" || a == "--help") {
      *help = true;
      return true;
    } else if (a == "--headless") {
      o->headless = true;
    } else if (a == "--list-clips") {
      o->list_clips = true;
    } else if (a == "--orbit") {
      o->orbit = true;
    } else if (a == "--instances") {
      if (!value(&v) || !parse_int(v, &n) || n < 1 || n > 10000) return fail("--instances needs a count in 1..10000");
      o->instances = int(n);
    } else if (a == "--window-shot") {
      if (!value(&o->window_shot)) return fail("--window-shot needs a file");
    } else if (a == "--grid") {
      o->grid = true;
    } else if (a == "--stream") {
      float rate = 0;
      if (!value(&v) || !parse_float(v, &rate) || !(rate >= 1)) return fail("--stream needs bytes per second (at least 1)");
      o->stream_rate = double(rate);
    } else if (a == "--stream-timeout") {
      float s = 0;
      if (!value(&v) || !parse_float(v, &s) || !(s > 0) || s > 86400) return fail("--stream-timeout needs seconds in (0, 86400]");
      o->stream_timeout = double(s);
    } else if (a == "--fullscreen") {
      o->fullscreen = true;
    } else if (a == "--exposure") {
      if (!value(&v) || !parse_float(v, &o->exposure) || std::abs(o->exposure) > 20) return fail("--exposure needs stops in -20..20");
    } else if (a == "--tonemap") {
      if (!value(&v)) return fail("--tonemap needs neutral|aces|none");
      if (v == "neutral") o->tone_map = ToneMap::kNeutral;
      else if (v == "aces") o->tone_map = ToneMap::kAces;
      else if (v == "none") o->tone_map = ToneMap::kNone;
      else return fail("--tonemap needs neutral|aces|none, got '" + v + "'");
    } else if (a == "--mouse") {
      if (!value(&v)) return fail("--mouse needs skelpm|three");
      if (v == "skelpm") o->mouse = MouseScheme::kSkelpm;
      else if (v == "three") o->mouse = MouseScheme::kThree;
      else return fail("--mouse needs skelpm|three, got '" + v + "'");
    } else if (a == "--wireframe") {
      o->wireframe = true;
    } else if (a == "--frames") {
      if (!value(&v) || !parse_int(v, &n) || n < 1 || n > 1000000) return fail("--frames needs a count in 1..1000000");
      o->frames = int(n);
      o->frames_given = true;
    } else if (a == "--every") {
      if (!value(&v) || !parse_int(v, &n) || n < 1) return fail("--every needs a positive count");
      o->screenshot_every = int(n);
    } else if (a == "--distance") {
      if (!value(&v)) return fail("--distance needs A or A:B");
      std::size_t c = v.find(':');
      if (!parse_float(v.substr(0, c), &o->distance_a) ||
          !parse_float(c == std::string::npos ? v.substr(0, c) : v.substr(c + 1), &o->distance_b) || o->distance_a <= 0 ||
          o->distance_b <= 0)
        return fail("--distance needs positive radii A or A:B, got '" + v + "'");
    } else if (a == "--lod") {
      if (!value(&v)) return fail("--lod needs auto|full|level:K|tris:N");
      if (v == "auto") {
        o->lod.mode = LodMode::kAuto;
      } else if (v == "full") {
        o->lod.mode = LodMode::kFull;
      } else if (v.rfind("level:", 0) == 0 && parse_int(v.substr(6), &n) && n >= 0) {
        o->lod.mode = LodMode::kLevel;
        o->lod.value = std::size_t(n);
      } else if (v.rfind("tris:", 0) == 0 && parse_int(v.substr(5), &n) && n >= 0) {
        o->lod.mode = LodMode::kTriangles;
        o->lod.value = std::size_t(n);
      } else if (v.rfind("chain:", 0) == 0) {
        o->lod.mode = LodMode::kChain;
        std::stringstream ss(v.substr(6));
        std::string f;
        float x = 0;
        while (std::getline(ss, f, ','))
          if (!parse_float(f, &x) || !(x > 0 && x <= 1)) return fail("--lod chain: needs fractions in (0, 1], got '" + v + "'");
          else o->lod.chain.push_back(x);
        if (o->lod.chain.empty()) return fail("--lod chain: needs fractions in (0, 1]");
      } else {
        return fail("--lod needs auto|full|level:K|tris:N|chain:F,.., got '" + v + "'");
      }
    } else if (a == "--tau") {
      if (!value(&v) || !parse_float(v, &o->tau) || o->tau <= 0) return fail("--tau needs a positive pixel count");
    } else if (a == "--geomorph") {
      if (!value(&v) || !parse_float(v, &o->geomorph_seconds) || o->geomorph_seconds < 0) return fail("--geomorph needs seconds >= 0");
    } else if (a == "--size") {
      long long w = 0, h = 0;
      std::size_t x = 0;
      if (!value(&v) || (x = v.find('x')) == std::string::npos || !parse_int(v.substr(0, x), &w) || !parse_int(v.substr(x + 1), &h) ||
          w < 1 || h < 1 || w > 16384 || h > 16384)
        return fail("--size needs WxH, e.g. 640x480");
      o->width = int(w);
      o->height = int(h);
    } else if (a == "--clip") {
      if (!value(&o->clip)) return fail("--clip needs a name");
    } else if (a == "--capture") {
      if (!value(&o->capture)) return fail("--capture needs a file");
    } else if (a == "--screenshot") {
      if (!value(&o->screenshot)) return fail("--screenshot needs a file");
    } else if (a == "--shading") {
      if (!value(&v)) return fail("--shading needs a mode");
      if (v == "material") o->shading = Shading::kMaterial;
      else if (v == "shaded") o->shading = Shading::kShaded;
      else if (v == "facets") o->shading = Shading::kFacets;
      else if (v == "silhouette") o->shading = Shading::kSilhouette;
      else if (v == "levels") o->shading = Shading::kFaceLevel;
      else if (v == "heat") o->shading = Shading::kHeat;
      else return fail("--shading needs material|shaded|facets|silhouette|levels|heat");
    } else if (!a.empty() && a[0] == '-') {
      return fail("Unrecognized option: " + a);
    } else if (o->file.empty()) {
      o->file = a;
    } else {
      return fail("one FILE only (got '" + o->file + "' and '" + a + "')");
    }
  }
  if (o->file.empty()) return fail("no FILE given");
  o->lod.select.tau_px = o->tau;
  o->lod.select.viewport_height = float(o->height);
  o->lod.geomorph = o->geomorph_seconds > 0;
  return true;
}

int find_clip(const pm::Scene& scene, const std::string& name) {
  if (name == "none") return -1;
  if (name.empty()) return scene.clips.empty() ? -1 : 0;
  for (std::size_t i = 0; i < scene.clips.size(); ++i)
    if (scene.clips[i].name == name) return int(i);
  auto lower = [](std::string t) {
    for (char& c : t) c = char(std::tolower(static_cast<unsigned char>(c)));
    return t;
  };
  for (std::size_t i = 0; i < scene.clips.size(); ++i)
    if (lower(scene.clips[i].name) == lower(name)) return int(i);
  return -2;
}

std::string clip_list(const pm::Scene& scene) {
  if (scene.clips.empty()) return "the file has no clips";
  std::string out;
  for (std::size_t i = 0; i < scene.clips.size(); ++i) {
    const pm::Clip& c = scene.clips[i];
    char len[32];
    std::snprintf(len, sizeof len, " (%.3g s)", double(c.end - c.start));
    out += (i ? ", '" : "'") + (c.name.empty() ? "clip " + std::to_string(i) : c.name) + "'" + len;
  }
  return out;
}

std::string unknown_clip(const pm::Scene& scene, const std::string& name) {
  return "no clip named '" + name + "' (" + clip_list(scene) + "; none: the rest pose)";
}

float lod_distance(const ViewModel& model, const Camera& camera) {
  float d = glm::length(camera.position() - (model.center() + model.offset()));
  return std::max(d - model.radius(), 0.01f * model.radius());
}

std::vector<ViewModel*> Crowd::list() const {
  std::vector<ViewModel*> out;
  for (const auto& m : models) out.push_back(m.get());
  return out;
}

void Crowd::set_pose(int clip, float t) {
  for (std::size_t i = 0; i < models.size(); ++i) {
    ViewModel& m = *models[i];
    if (clip < 0 || clip >= int(m.scene().clips.size())) {
      m.set_pose(-1, 0);
      continue;
    }
    const pm::Clip& c = m.scene().clips[std::size_t(clip)];
    float len = c.end - c.start;
    m.set_pose(clip, c.start + (len > 0 ? std::fmod(t + time_offsets[i] * len, len) : 0.0f));
  }
}

std::size_t Crowd::update_lod(const LodSettings& lod, const Camera& camera, float dt) {
  std::size_t n = 0;
  for (auto& m : models) n += m->update_lod(lod, lod_distance(*m, camera), dt);
  return n;
}

std::size_t Crowd::triangles() const {
  std::size_t n = 0;
  for (const auto& m : models) n += m->triangles();
  return n;
}

std::size_t Crowd::morphing() const {
  std::size_t n = 0;
  for (const auto& m : models) n += m->morphing();
  return n;
}

void Crowd::frame_clip(int clip) {
  const Sphere s = models[0]->clip_sphere(clip);
  // The grid is centred on the model's rest centre; the corner cells reach sqrt(2) half-widths out.
  const float half = models.size() > 1 ? 0.5f * (std::ceil(std::sqrt(float(models.size()))) - 1) * spacing : 0.0f;
  center = s.center;
  radius = std::sqrt(2.0f) * half + s.radius;
  floor = s.floor;
}

glm::vec4 ground_grid(const Crowd& crowd) {
  const float want = 0.2f * crowd.radius, decade = std::pow(10.0f, std::floor(std::log10(want)));
  const float step = want >= 5 * decade ? 5 * decade : want >= 2 * decade ? 2 * decade : decade;
  return glm::vec4(crowd.center.x, crowd.floor, crowd.center.z, step);
}

bool StreamFraming::frame(Crowd& crowd, const Sphere& kept, int clip, bool whole) {
  const float r = rest.radius;
  if (r > 0 && !whole && std::abs(crowd.radius - r) <= 0.05f * r && glm::length(crowd.center - rest.center) <= 0.05f * r) {
    crowd.center = kept.center, crowd.radius = kept.radius, crowd.floor = kept.floor;
    return false;
  }
  rest = Sphere{crowd.center, crowd.radius, crowd.floor};
  crowd.frame_clip(clip);
  return true;
}

Camera home_camera(const Crowd& crowd, float radii) {
  Camera c;
  c.target = crowd.center;
  c.distance = radii * crowd.radius;
  c.pitch = crowd.models.size() > 1 ? 0.576f : 0.15f;  // 33 degrees down over a crowd
  return c;
}

std::size_t Crowd::level() const {
  std::size_t n = 0;
  for (const auto& m : models) n += m->level();
  return n;
}

Crowd make_crowd(std::unique_ptr<ViewModel> model, int instances) {
  Crowd c;
  const float r = model->radius();
  if (instances <= 1) {
    c.models.push_back(std::move(model));
    c.time_offsets.push_back(0.0f);
    c.frame_clip(-1);
    return c;
  }
  const int side = int(std::ceil(std::sqrt(double(instances))));
  const float spacing = 2.5f * r, half = 0.5f * float(side - 1) * spacing;
  c.spacing = spacing;
  std::shared_ptr<const pm::Container> shared = model->shared_container();
  model.reset();
  for (int i = 0; i < instances; ++i) {
    auto m = std::make_unique<ViewModel>(shared, -1.0f);
    m->set_offset(glm::vec3(float(i % side) * spacing - half, 0.0f, float(i / side) * spacing - half));
    c.models.push_back(std::move(m));
    c.time_offsets.push_back(std::fmod(0.6180340f * float(i), 1.0f));
  }
  c.frame_clip(-1);
  return c;
}

std::size_t instance_cpu_bytes(const ViewModel& m) {
  std::size_t n = (m.node_globals().size()) * sizeof(glm::mat4);
  for (const pm::Skin& s : m.scene().skins) n += s.joints.size() * sizeof(glm::mat4);
  for (const DomainView& d : m.domains()) {
    n += d.lod->indices().size() * 4 + d.pm->primitives.size() * 4 + d.pm->face_count() * 2;  // LodState
    n += d.face_level.size() * 4;
    if (d.morph) n += d.pm->wedge_count() * (2 * sizeof(glm::vec3) + sizeof(pm::JointSet) + sizeof(pm::WeightSet) + 16);
  }
  return n;
}

std::string numbered_path(const std::string& pattern, int frame) {
  // Only the first "%d" is replaced; the pattern is never a printf format (a user's "%n" or "%x"
  // stays as it is).
  const std::size_t at = pattern.find("%d");
  if (at == std::string::npos) return pattern;
  return pattern.substr(0, at) + std::to_string(frame) + pattern.substr(at + 2);
}

bool write_png(const std::string& path, int width, int height, const std::vector<uint8_t>& rgba) {
  return stbi_write_png(path.c_str(), width, height, 4, rgba.data(), width * 4) != 0;
}

bool read_clips(const Options& o, pm::Scene* scene, std::string* error) {
  if (!is_url(o.file)) {
    std::unique_ptr<ViewModel> m = load_model(o.file, 0.0f, error);
    if (m) *scene = m->scene();
    return m != nullptr;
  }
  std::unique_ptr<ByteSource> source = open_source(o.file, o.stream_rate, o.stream_timeout, error);
  if (!source) return false;
  StreamModel stream(std::move(source), o.file, 0.0f);
  const auto t0 = std::chrono::steady_clock::now();
  for (;;) {
    const bool built = stream.update(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    if (const pm::Scene* head = stream.complete_head()) {
      *scene = *head;
      return true;
    }
    if (built && stream.whole()) {  // not streamable: its clips come with the whole file
      *scene = stream.take_model()->scene();
      return true;
    }
    if (stream.ended()) {
      *error = stream.message().empty() ? o.file + ": the stream ended before its clips arrived" : stream.message();
      return false;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

bool run_headless(const Options& o, std::vector<FrameStats>* stats, std::string* error, HeadlessSummary* summary) {
  std::string note;
  std::unique_ptr<ViewModel> first;
  std::unique_ptr<StreamModel> stream;
  uint64_t file_bytes = 0;
  if (o.streaming()) {
    std::unique_ptr<ByteSource> source = open_source(o.file, o.stream_rate, o.stream_timeout, error);
    if (!source) return false;
    stream = std::make_unique<StreamModel>(std::move(source), o.file, o.geomorph_seconds);
  } else {
    first = load_model(o.file, o.geomorph_seconds, error, &note);
    if (!first) return false;
    if (!note.empty()) std::fprintf(stderr, "pmview: note: %s\n", note.c_str());
    std::error_code ec;
    file_bytes = uint64_t(std::filesystem::file_size(o.file, ec));
  }
  std::unique_ptr<GlContext> ctx = create_osmesa_context(o.width, o.height, error);
  if (!ctx) return false;
  Renderer r;
  if (!r.init(*ctx, error)) return false;

  // What is drawn: the crowd of the model now. A stream replaces it as levels arrive; the clip and
  // the LOD settings are those of the first model throughout, the framing (and so the camera)
  // follows the model as it grows (StreamFraming).
  Crowd crowd;
  int clip = -1;
  DrawOptions draw;
  draw.shading = o.shading;
  draw.wireframe = o.wireframe;
  draw.exposure = o.exposure;
  draw.tone_map = o.tone_map;
  bool framed = false, reframed = false, clip_known = false;
  StreamFraming framing;
  auto show = [&](std::unique_ptr<ViewModel> m) {
    if (!clip_known && (!stream || stream->clips_arrived())) {  // a stream's first levels may come before its clips
      clip = find_clip(m->scene(), o.clip);
      if (clip == -2) {
        *error = unknown_clip(m->scene(), o.clip);
        return false;
      }
      clip_known = true;
    }
    if (!framed) {
      if (o.lod.mode == LodMode::kLevel && o.lod.value > m->max_level() && !stream)
        std::fprintf(stderr, "pmview: note: --lod level:%zu is past the finest level, %zu: showing that\n", o.lod.value,
                     m->max_level());
    }
    const Sphere kept{crowd.center, crowd.radius, crowd.floor};
    crowd = make_crowd(std::move(m), o.instances);
    if (!framed) draw.heat_joint = heaviest_joint(*crowd.models[0]);
    reframed = framing.frame(crowd, kept, clip, stream && stream->whole()) && framed;
    framed = true;
    if (o.grid) draw.grid = ground_grid(crowd);
    r.images_pending = stream && !stream->whole();  // a stream's images come last
    r.upload(crowd.list());
    return true;
  };
  if (first && !show(std::move(first))) return false;

  std::ofstream csv;
  if (!o.capture.empty()) {
    csv.open(o.capture);
    if (!csv) {
      *error = "cannot write " + o.capture;
      return false;
    }
    csv << "frame,time,distance_radii,distance_world,level,triangles,vsplits,lod_ms,draw_ms,draw_wall_ms,morphing,bytes\n";
  }
  Camera cam;
  bool cam_set = false;
  const float dt = 1.0f / o.fps;
  // A stream without --frames runs until it ended (a URL ends by its timeout at the latest).
  const bool until_end = stream && !o.frames_given;
  const int frames = until_end ? 1000000 : o.frames;
  const auto wall0 = std::chrono::steady_clock::now();
  for (int f = 0; f < frames; ++f) {
    float s = frames > 1 && !until_end ? float(f) / float(frames - 1) : 0.0f;
    FrameStats st;
    st.time = float(f) * dt;
    bool last = f == frames - 1;
    if (stream) {
      // HTTP arrives by the wall clock: the frames keep pace with it (never ahead of it).
      if (stream->real_time())
        std::this_thread::sleep_until(wall0 + std::chrono::duration<double>(double(f) * double(dt)));
      if (stream->update(double(st.time)) && !show(stream->take_model())) return false;
      if (until_end && stream->ended()) last = true;
    }
    const uint64_t bytes = stream ? stream->bytes() : file_bytes;
    if (crowd.models.empty()) {  // nothing drawable yet
      if (csv.is_open())
        csv << f << ',' << st.time << ",0,0,0,0,0,0,0,0,0," << bytes << '\n';
      if (last) break;
      continue;
    }
    if (!cam_set || reframed) cam = home_camera(crowd, o.distance_a), cam_set = true, reframed = false;
    cam.distance = crowd.radius * (o.distance_a + (o.distance_b - o.distance_a) * s);
    cam.yaw = o.orbit ? 6.2831853f * float(f) / float(frames) : 0.0f;
    crowd.set_pose(clip, st.time);
    auto t0 = std::chrono::steady_clock::now();
    st.vsplits = crowd.update_lod(o.lod, cam, dt);
    auto t1 = std::chrono::steady_clock::now();
    r.sync();
    st.lod_ms = std::chrono::duration<double, std::milli>(t1 - t0).count();
    r.finish();
    auto t2 = std::chrono::steady_clock::now();
    draw.time = st.time;
    st.draw_ms = r.draw(cam, draw, o.width, o.height);
    r.finish();
    st.draw_wall_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t2).count();
    st.distance = cam.distance;
    st.level = crowd.level();
    st.triangles = crowd.triangles();
    st.morphing = crowd.morphing();
    if (csv.is_open())
      csv << f << ',' << st.time << ',' << st.distance / crowd.radius << ',' << st.distance << ',' << st.level << ','
          << st.triangles << ',' << st.vsplits << ',' << st.lod_ms << ',' << st.draw_ms << ',' << st.draw_wall_ms << ','
          << st.morphing << ',' << bytes << '\n';
    const bool shot = !o.screenshot.empty() && (last || (o.screenshot_every > 0 && f % o.screenshot_every == 0));
    if (shot) {
      const std::string path = o.screenshot_every > 0 ? numbered_path(o.screenshot, f) : o.screenshot;
      if (!write_png(path, o.width, o.height, r.read_pixels(o.width, o.height))) {
        *error = "cannot write " + path;
        return false;
      }
    }
    if (stats) stats->push_back(st);
    if (last) break;
  }
  if (stream) {
    if (summary) {
      summary->streamed = true;
      summary->first_time = stream->first_time();
      summary->first_bytes = stream->first_bytes();
      summary->bytes = stream->bytes();
      summary->total = stream->total();
      summary->level = stream->level();
      summary->max_level = stream->max_level();
      summary->message = stream->message();
      summary->note = stream->note();
    }
    if (crowd.models.empty()) {
      *error = "stream: " + (stream->message().empty() ? o.file + ": nothing drawable arrived" : stream->message()) + " (" +
               std::to_string(stream->bytes()) + " bytes received, nothing drawable)";
      return false;
    }
  }
  if (summary) {
    summary->instance_cpu_bytes = instance_cpu_bytes(*crowd.models[0]);
    summary->instance_gpu_bytes = r.instance_bytes(0);
    summary->shared_gpu_bytes = r.shared_bytes();
  }
  return true;
}

}  // namespace pmview
