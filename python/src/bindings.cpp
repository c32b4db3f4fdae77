// skelpm._skelpm: the C++ side of the Python package (python/skelpm). Thin: building goes through
// pmbuild's build_file() (pm/tools/build_file.h) and evaluation through pmeval's evaluate()
// (eval/evaluate.h), so messages and figures are the tools' own. The GIL is released around every
// call that reads, builds or samples.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstring>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

#include "batch.h"
#include "build_file.h"
#include "eval/evaluate.h"
#include "pm/container.h"
#include "pm/lod_state.h"
#include "pm/select.h"
#include "pm/split_order.h"

namespace py = pybind11;

namespace {

// Raised as skelpm.Error; the message is the tool's line without its "pmbuild: " / "pmeval: " prefix.
struct Error : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// pmbuild's lines ("pmbuild: ...\n", one or more) as one message: each line without the prefix.
std::string tool_message(const std::string& text, const std::string& prefix) {
  std::istringstream in(text);
  std::string out;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind(prefix, 0) == 0) line = line.substr(prefix.size());
    if (line.empty()) continue;
    out += (out.empty() ? "" : "\n") + line;
  }
  return out.empty() ? "failed with no message" : out;
}

py::object json_loads(const std::string& text) {
  return py::module_::import("json").attr("loads")(text);
}

// pmbuild's options from the dict the package passes (keys as pmbuild::Options' fields).
pmbuild::Options options_of(const py::dict& d) {
  pmbuild::Options o;
  for (auto [key, value] : d) {
    const std::string k = key.cast<std::string>();
    if (k == "frames") o.frames = value.cast<int>();
    else if (k == "extremes") o.extremes = value.cast<std::string>();
    else if (k == "extreme_deg") o.extreme_deg = value.cast<float>();
    else if (k == "max_poses") o.max_poses = value.cast<int>();
    else if (k == "no_bind") o.no_bind = value.cast<bool>();
    else if (k == "bind_only") o.bind_only = value.cast<bool>();
    else if (k == "placement") o.placement = value.cast<std::string>();
    else if (k == "combine") o.combine = value.cast<std::string>();
    else if (k == "weights") o.weights = value.cast<std::string>();
    else if (k == "lods") o.lods = value.cast<std::string>();
    else if (k == "streamable") o.streamable = value.cast<bool>();
    else if (k == "ratio") o.ratio = value.cast<double>();
    else if (k == "target_tris") o.target_tris = value.cast<long>();
    else if (k == "budget_mb") o.budget_mb = value.cast<std::size_t>();
    else if (k == "threads") o.threads = value.cast<int>();
    else throw py::key_error("unknown pmbuild option " + k);
  }
  return o;
}

pmbuild::Settings settings_for(const py::dict& options) {
  pmbuild::Settings s;
  std::string error;
  if (!pmbuild::settings_of(options_of(options), &s, &error)) throw Error(error);
  return s;
}

py::dict build(const std::string& input, const std::string& output, const py::dict& options,
               const std::string& report_path, bool keep_report) {
  pmbuild::Settings s = settings_for(options);
  s.quiet = true;  // warnings come back in the summary, not on stderr
  s.file_line = false;
  s.keep_report = keep_report;
  pmbuild::FileSummary summary;
  std::ostringstream err;
  int status = 1;
  {
    py::gil_scoped_release release;
    try {
      status = pmbuild::build_file(s, input, output, report_path, err, [] { return true; }, &summary);
    } catch (const std::bad_alloc&) {
      err << "pmbuild: out of memory\n";
    } catch (const std::exception& e) {
      err << "pmbuild: " << e.what() << "\n";
    }
  }
  if (status != 0) throw Error(tool_message(err.str(), "pmbuild: "));
  py::dict d;
  d["input"] = summary.input;
  d["output"] = summary.output;
  d["triangles_in"] = summary.triangles_in;
  d["triangles_out"] = summary.triangles_out;
  d["triangles_coarsest"] = summary.triangles_coarsest;
  d["domains"] = summary.domains;
  d["levels"] = summary.levels;
  d["poses"] = summary.poses;
  d["pose_text"] = summary.pose_text + summary.capped;
  d["warnings"] = summary.warnings;
  py::dict t;
  t["load_ms"] = summary.load_ms;
  t["build_ms"] = summary.build_ms;
  t["write_ms"] = summary.write_ms;
  t["total_ms"] = summary.total_ms;
  d["timings"] = t;
  d["report"] = summary.report.empty() ? py::object(py::none()) : json_loads(summary.report);
  d["line"] = tool_message(summary.line, "pmbuild: ");
  return d;
}

py::object evaluate(const std::string& original, const std::string& result, const std::vector<long>& levels,
                    const std::vector<double>& tris, const std::vector<double>& ratios, int frames, int random,
                    int samples, bool bind_only, int threads) {
  pm::eval::EvaluateOptions o;
  o.original = original;
  o.result = result;
  o.levels = levels;
  o.tris = tris;
  o.ratios = ratios;
  o.frames = frames;
  o.random = random;
  o.samples = samples;
  o.bind_only = bind_only;
  o.threads = threads;
  std::string text, error;
  {
    py::gil_scoped_release release;
    try {
      text = pm::eval::evaluate(o).figures.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
    } catch (const std::bad_alloc&) {
      error = "out of memory";
    } catch (const std::exception& e) {
      error = e.what();
    }
  }
  if (!error.empty()) throw Error(error);
  return json_loads(text);
}

// Batch mode, one file, as pmbuild's batch builds it: its warnings (built) or errors (failed)
// come back as pmbuild prints them.
py::tuple batch_build(const std::string& input, const std::string& output, const py::dict& options) {
  pmbuild::Settings s = settings_for(options);
  s.file_line = false;
  std::ostringstream text;
  int status = 1;
  {
    py::gil_scoped_release release;
    try {
      status = pmbuild::build_file(s, input, output, "", text, [] { return true; });
    } catch (const std::exception& e) {  // as run_batch reports it
      text << "pmbuild: " << e.what() << "\n";
    }
  }
  std::string messages = text.str();
  if (status != 0 && messages.empty()) messages = "failed with no message";
  return py::make_tuple(status, messages);
}

// run_batch's phases (batch.h) for the Dask driver.
struct BatchRun {
  std::vector<pmbuild::BatchJob> jobs;
  std::string out_dir;
  pmbuild::BatchOptions options;
  pmbuild::BatchPlan plan;
  std::string planned;  // what plan_batch printed (the manifest's damage)

  BatchRun(const std::vector<std::tuple<std::string, std::string, std::string>>& list, const std::string& dir,
           const std::string& signature, const std::string& builder, bool force, bool quiet)
      : out_dir(dir) {
    for (const auto& [in, out, error] : list) jobs.push_back({in, out, error});
    options.signature = signature;
    options.builder = builder;
    options.force = force;
    options.quiet = quiet;
    std::ostringstream err;
    if (!pmbuild::plan_batch(jobs, out_dir, options, &plan, err)) throw Error(tool_message(err.str(), "pmbuild: "));
    planned = err.str();
  }
  std::string outcome(std::size_t i) const {
    static const char* names[] = {"not run", "built", "skipped", "failed"};
    return names[int(plan.outcome.at(i))];
  }
  void record(std::size_t i, bool built, const std::string& messages, const std::string& builder) {
    if (i >= jobs.size()) throw py::index_error("job " + std::to_string(i));
    plan.outcome[i] = built ? pmbuild::Outcome::kBuilt : pmbuild::Outcome::kFailed;
    plan.messages[i] = messages;
    plan.built_by[i] = builder;
    if (built && !messages.empty()) ++plan.warned;
  }
  py::tuple finish() {
    std::ostringstream out, err;
    const int status = pmbuild::finish_batch(jobs, out_dir, options, plan, out, err);
    return py::make_tuple(status, out.str(), err.str());
  }
};

// An opened container: its domains, one cursor each, and the model's split order. Never moves
// once made (the cursors point into the domains), so it lives behind a shared_ptr that every
// array handed to Python keeps alive.
struct ModelData {
  std::string path;
  pm::Container container;
  pm::SplitOrder order;
  std::vector<pm::LodState> states;
  std::size_t level = 0;
};
using ModelPtr = std::shared_ptr<ModelData>;

// A capsule that owns a reference to the model: the base of every array viewing its memory.
py::capsule keep(const ModelPtr& m) {
  return py::capsule(new ModelPtr(m), [](void* p) { delete static_cast<ModelPtr*>(p); });
}

template <class T>
py::array view(const ModelPtr& m, const T* data, std::vector<py::ssize_t> shape, std::vector<py::ssize_t> strides) {
  py::array a(py::dtype::of<T>(), std::move(shape), std::move(strides), data, keep(m));
  a.attr("setflags")(py::arg("write") = false);  // the cursor's and the file's memory: not the caller's to change
  return a;
}

struct Domain {
  ModelPtr model;
  std::size_t index = 0;
  const pm::ProgressiveMesh& pm() const { return model->container.domains[index]; }
  const pm::LodState& state() const { return model->states[index]; }

  py::array positions() const {
    const auto& p = pm().positions;
    return view<float>(model, p.empty() ? nullptr : &p[0].x, {py::ssize_t(p.size()), 3}, {sizeof(glm::vec3), sizeof(float)});
  }
  py::object normals() const {
    const auto& p = pm().normals;
    if (p.empty()) return py::none();
    return view<float>(model, &p[0].x, {py::ssize_t(p.size()), 3}, {sizeof(glm::vec3), sizeof(float)});
  }
  py::object uvs() const {
    const auto& p = pm().uvs;
    if (p.empty()) return py::none();
    return view<float>(model, &p[0].x, {py::ssize_t(p.size()), 2}, {sizeof(glm::vec2), sizeof(float)});
  }
  // JOINTS_0..n / WEIGHTS_0..n side by side: (wedges, 4 * influence_sets), a strided view.
  py::object joints() const {
    const auto& j = pm().joints;
    if (j.empty() || pm().influence_sets == 0) return py::none();
    return view<uint16_t>(model, j[0].data(), {py::ssize_t(j.size()), 4 * pm().influence_sets},
                          {sizeof(pm::JointSet), sizeof(uint16_t)});
  }
  py::object weights() const {
    const auto& w = pm().weights;
    if (w.empty() || pm().influence_sets == 0) return py::none();
    return view<float>(model, w[0].data(), {py::ssize_t(w.size()), 4 * pm().influence_sets},
                       {sizeof(pm::WeightSet), sizeof(float)});
  }
  py::array errors() const {
    const auto& e = pm().errors;
    return view<float>(model, e.data(), {py::ssize_t(e.size())}, {sizeof(float)});
  }
  // Primitive p's live triangles at the current level: (faces, 3), a view of the cursor's buffer.
  py::array primitive_indices(std::size_t p) const {
    if (p >= pm().primitives.size()) throw py::index_error("primitive " + std::to_string(p) + " of " + std::to_string(pm().primitives.size()));
    const uint32_t* begin = state().indices().data() + 3 * std::size_t(pm().primitives[p].face_begin);
    return view<uint32_t>(model, begin, {py::ssize_t(state().active_faces(p)), 3}, {3 * sizeof(uint32_t), sizeof(uint32_t)});
  }
  // Every primitive's live triangles: a view for one primitive, else a copy of the runs.
  py::array indices() const {
    if (pm().primitives.size() == 1) return primitive_indices(0);
    std::size_t total = 0;
    for (std::size_t p = 0; p < pm().primitives.size(); ++p) total += state().active_faces(p);
    py::array_t<uint32_t> out({py::ssize_t(total), py::ssize_t(3)});
    uint32_t* dst = out.mutable_data();
    for (std::size_t p = 0; p < pm().primitives.size(); ++p) {
      const std::size_t n = 3 * std::size_t(state().active_faces(p));
      std::memcpy(dst, state().indices().data() + 3 * std::size_t(pm().primitives[p].face_begin), n * sizeof(uint32_t));
      dst += n;
    }
    return out;
  }
  py::list primitives() const {
    py::list out;
    for (std::size_t p = 0; p < pm().primitives.size(); ++p) {
      const pm::PmPrimitive& q = pm().primitives[p];
      py::dict d;
      d["mesh"] = q.mesh;
      d["primitive"] = q.primitive;
      d["material"] = q.material;
      d["wedge_begin"] = q.wedge_begin;
      d["wedge_count"] = q.wedge_count;
      d["face_begin"] = q.face_begin;
      d["face_count"] = q.face_count;
      d["base_faces"] = q.base_faces;
      d["active_faces"] = state().active_faces(p);
      out.append(d);
    }
    return out;
  }
};

struct Model {
  ModelPtr m;

  std::size_t levels() const { return m->order.max_level(); }
  py::array errors() const {
    const auto& e = m->order.errors();
    return view<float>(m, e.data(), {py::ssize_t(e.size())}, {sizeof(float)});
  }
  py::array_t<int64_t> triangle_counts() const {
    py::array_t<int64_t> out(py::ssize_t(levels() + 1));
    for (std::size_t l = 0; l <= levels(); ++l) out.mutable_at(py::ssize_t(l)) = int64_t(m->order.triangles(l));
    return out;
  }
  void set_level(long level) {
    if (level < 0 || std::size_t(level) > levels())
      throw py::index_error("level " + std::to_string(level) + " is not a level of " + m->path + " (0 .. " +
                            std::to_string(levels()) + ")");
    const std::vector<std::size_t> per = m->order.domain_levels(std::size_t(level));
    for (std::size_t d = 0; d < m->states.size(); ++d) m->states[d].set_level(per[d]);
    m->level = std::size_t(level);
  }
  std::vector<Domain> domains() const {
    std::vector<Domain> out;
    for (std::size_t d = 0; d < m->container.domains.size(); ++d) out.push_back(Domain{m, d});
    return out;
  }
  std::size_t select_level(float distance, float tau_px, float viewport_height, float fovy, py::object current) const {
    pm::SelectOptions o;
    o.tau_px = tau_px;
    o.viewport_height = viewport_height;
    o.fovy = fovy;
    if (!(tau_px > 0.0f)) throw py::value_error("tau_px must be > 0");
    if (!(viewport_height > 0.0f)) throw py::value_error("viewport height must be > 0");
    if (!(fovy > 0.0f && fovy < 3.14159265f)) throw py::value_error("fovy must be in (0, pi) radians");
    if (current.is_none()) return pm::select_level(m->order, distance, o);
    return pm::select_level(m->order, distance, o, std::min<std::size_t>(current.cast<std::size_t>(), levels()));
  }
};

Model open(const std::string& path, std::size_t memory_budget_mb) {
  auto m = std::make_shared<ModelData>();
  m->path = path;
  std::string error;
  {
    py::gil_scoped_release release;
    pm::LoadOptions lo;
    lo.memory_budget = memory_budget_mb << 20;
    try {
      auto opened = pm::open_model(path, lo);
      if (!opened)
        error = opened.error().message;
      else if (opened->domains.empty())
        error = path + ": not a progressive-mesh container (no " + std::string(pm::kExtensionName) +
                " extension; skelpm.build makes one)";
      else
        m->container = std::move(*opened);
    } catch (const std::bad_alloc&) {
      error = "out of memory";
    }
    if (error.empty()) {
      m->order = pm::SplitOrder(m->container.domains);
      m->states.reserve(m->container.domains.size());
      for (const pm::ProgressiveMesh& d : m->container.domains) m->states.emplace_back(d);
    }
  }
  if (!error.empty()) throw Error(error);
  Model model{m};
  model.set_level(long(model.levels()));  // the finest level, as the file's own indices draw it
  return model;
}

}  // namespace

PYBIND11_MODULE(_skelpm, mod) {
  mod.doc() = "skelpm's C++ core (pmbuild's build, the container reader, pmeval's metric); use the skelpm package";
  py::register_exception<Error>(mod, "Error", PyExc_Exception);
  mod.attr("FORMAT_VERSION") = std::to_string(pm::kArraysFormatMajor) + "." + std::to_string(pm::kArraysFormatMinor);
  mod.def("build", &build, py::arg("input"), py::arg("output"), py::arg("options"), py::arg("report_path"),
          py::arg("keep_report"), "pmbuild's build of one file (skelpm.build wraps it).");
  mod.def("batch_build", &batch_build, py::arg("input"), py::arg("output"), py::arg("options"),
          "Batch mode's build of one file: (status, messages as pmbuild prints them).");
  mod.def("batch_jobs", [](const std::vector<std::string>& inputs, const std::vector<std::string>& lists, const std::string& out_dir) {
    std::vector<pmbuild::BatchJob> jobs;
    std::vector<std::string> warnings;
    std::string error;
    if (!pmbuild::batch_jobs(inputs, lists, out_dir, &jobs, &error, &warnings)) throw Error(error);
    std::vector<std::tuple<std::string, std::string, std::string>> out;
    for (const pmbuild::BatchJob& j : jobs) out.emplace_back(j.input, j.output, j.error);
    return py::make_tuple(out, warnings);
  }, py::arg("inputs"), py::arg("lists"), py::arg("out_dir"),
     "pmbuild's batch jobs: ([(input, output, error)], skip warnings); Error when an input cannot be read.");
  mod.def("batch_signature", [](const py::dict& options) { return pmbuild::batch_signature(options_of(options)); },
          py::arg("options"));
  mod.def("builder_text", &pmbuild::builder_text, py::arg("digest"));
  mod.def("file_digest", &pmbuild::file_digest, py::arg("path"));
  mod.def("progress_text", &pmbuild::progress_text, py::arg("done"), py::arg("total"), py::arg("failed"));
  py::class_<BatchRun>(mod, "BatchRun", "pmbuild's batch plan and record (batch.h's plan_batch and finish_batch)")
      .def(py::init<const std::vector<std::tuple<std::string, std::string, std::string>>&, const std::string&,
                    const std::string&, const std::string&, bool, bool>(),
           py::arg("jobs"), py::arg("out_dir"), py::arg("signature"), py::arg("builder"), py::arg("force"), py::arg("quiet"))
      .def_property_readonly("todo", [](const BatchRun& r) { return r.plan.todo; })
      .def_property_readonly("planned", [](const BatchRun& r) { return r.planned; })
      .def_property_readonly("size", [](const BatchRun& r) { return r.jobs.size(); })
      .def("job", [](const BatchRun& r, std::size_t i) { return py::make_tuple(r.jobs.at(i).input, r.jobs.at(i).output); })
      .def("outcome", &BatchRun::outcome)
      .def("record", &BatchRun::record, py::arg("index"), py::arg("built"), py::arg("messages"), py::arg("builder"))
      .def("finish", &BatchRun::finish);
  mod.def("evaluate", &evaluate, py::arg("original"), py::arg("result"), py::arg("levels"), py::arg("tris"),
          py::arg("ratios"), py::arg("frames"), py::arg("random"), py::arg("samples"), py::arg("bind_only"),
          py::arg("threads"), "pmeval's figures as a dict (skelpm.evaluate wraps it).");
  mod.def("open", &open, py::arg("path"), py::arg("memory_budget_mb") = 4096, "Opens a container (skelpm.open wraps it).");

  py::class_<Domain>(mod, "Domain",
                     "One domain of a container: the primitives that share one skin (or one static mesh), with "
                     "its own wedges, skin and cursor. Arrays are read-only views of the model's memory (they "
                     "keep it alive); index arrays follow the current level.")
      .def_property_readonly("skin", [](const Domain& d) { return d.pm().skin; }, "skin index, -1 for a static mesh")
      .def_property_readonly("levels", [](const Domain& d) { return d.pm().vsplit_count(); }, "vertex splits (levels 0 .. levels)")
      .def_property_readonly("level", [](const Domain& d) { return d.state().level(); }, "this domain's current level")
      .def_property_readonly("triangles", [](const Domain& d) { return d.state().triangle_count(); }, "live triangles")
      .def_property_readonly("influence_sets", [](const Domain& d) { return d.pm().influence_sets; })
      .def_property_readonly("positions", &Domain::positions, "(wedges, 3) float32, every wedge ever active")
      .def_property_readonly("normals", &Domain::normals, "(wedges, 3) float32 or None")
      .def_property_readonly("uvs", &Domain::uvs, "(wedges, 2) float32 (TEXCOORD_0) or None")
      .def_property_readonly("joints", &Domain::joints, "(wedges, 4 * influence_sets) uint16 or None (static)")
      .def_property_readonly("weights", &Domain::weights, "(wedges, 4 * influence_sets) float32 or None (static)")
      .def_property_readonly("errors", &Domain::errors, "(levels,) float32: error omitted before each split, world units")
      .def_property_readonly("indices", &Domain::indices, "(triangles, 3) uint32 of the current level (a view for one primitive)")
      .def_property_readonly("primitives", &Domain::primitives, "list of dicts: glTF mesh, primitive, material, ranges, active_faces")
      .def("primitive_indices", &Domain::primitive_indices, py::arg("primitive"),
           "(active faces, 3) uint32 view of one primitive's live triangles");

  py::class_<Model>(mod, "Model")
      .def_property_readonly("path", [](const Model& m) { return m.m->path; })
      .def_property_readonly("levels", &Model::levels)
      .def_property_readonly("level", [](const Model& m) { return m.m->level; })
      .def_property_readonly("errors", &Model::errors)
      .def_property_readonly("triangle_counts", &Model::triangle_counts)
      .def_property_readonly("triangles", [](const Model& m) { return m.m->order.triangles(m.m->level); })
      .def_property_readonly("domains", &Model::domains)
      .def_property_readonly("clips", [](const Model& m) {
        std::vector<std::string> names;
        for (const pm::Clip& c : m.m->container.scene.clips) names.push_back(c.name);
        return names;
      })
      .def_property_readonly("skins", [](const Model& m) {
        py::list out;
        const pm::Scene& s = m.m->container.scene;
        for (const pm::Skin& k : s.skins) {
          std::vector<std::string> joints;
          for (int j : k.joints) joints.push_back(j >= 0 && std::size_t(j) < s.nodes.size() ? s.nodes[std::size_t(j)].name : "");
          py::dict d;
          d["name"] = k.name;
          d["joints"] = joints;
          out.append(d);
        }
        return out;
      })
      .def("set_level", &Model::set_level, py::arg("level"))
      .def("level_with_fraction", [](const Model& m, double f) { return m.m->order.level_with_fraction(f); }, py::arg("fraction"))
      .def("level_with_triangles", [](const Model& m, std::size_t n) { return m.m->order.level_with_triangles(n); }, py::arg("triangles"))
      .def("select_level", &Model::select_level, py::arg("distance"), py::arg("tau_px"), py::arg("viewport_height"),
           py::arg("fovy"), py::arg("current"));
}
