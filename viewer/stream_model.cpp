#include "stream_model.h"

#include <cstring>

#include <nlohmann/json.hpp>

#include "pm/container.h"

namespace pmview {
namespace {

enum class Streamable { kUnknown = 0, kYes = 1, kNo = 2 };

// Whether the JSON chunk at the start of `b` (once it is all there) declares a stream section
// (format 3.x): a format 2.x container or a plain glTF is shown once it arrived whole.
Streamable declares_stream(const std::vector<uint8_t>& b) {
  if (b.size() < 20) return Streamable::kUnknown;
  if (std::memcmp(b.data(), "glTF", 4) != 0) return Streamable::kNo;
  uint32_t length;
  std::memcpy(&length, b.data() + 12, 4);
  if (b.size() - 20 < length) return Streamable::kUnknown;
  const auto doc = nlohmann::json::parse(b.begin() + 20, b.begin() + 20 + std::ptrdiff_t(length), nullptr, false);
  if (doc.is_discarded() || !doc.is_object()) return Streamable::kNo;
  const auto ext = doc.find("extensions");
  if (ext == doc.end() || !ext->is_object()) return Streamable::kNo;
  const auto pm = ext->find(pm::kExtensionName);
  return pm != ext->end() && pm->is_object() && pm->contains("stream") ? Streamable::kYes : Streamable::kNo;
}

}  // namespace

StreamModel::StreamModel(std::unique_ptr<ByteSource> source, std::string name, float geomorph_seconds,
                         const pm::LoadOptions& options)
    : source_(std::move(source)), name_(std::move(name)), geomorph_seconds_(geomorph_seconds), options_(options) {}

uint64_t StreamModel::total() const {
  if (reader_.declared_size() > 0) return reader_.declared_size();
  return source_->size();
}

std::size_t StreamModel::level() const { return level_; }

std::size_t StreamModel::max_level() const {
  if (whole_) return max_level_;
  return reader_.has_header() ? reader_.max_level() : 0;
}

void StreamModel::say(const std::string& m) {
  if (m.empty() || message_.find(m) != std::string::npos) return;
  message_ += (message_.empty() ? "" : "; ") + m;
}

bool StreamModel::update(double t) {
  if (ended_) return pending_ != nullptr;
  std::vector<uint8_t> chunk;
  const ByteSource::State state = source_->read(t, &chunk);
  if (!chunk.empty()) {
    bytes_.insert(bytes_.end(), chunk.begin(), chunk.end());
    if (!reader_.failed()) reader_.feed(chunk.data(), chunk.size());
  }
  if (!head_complete_ && !head_failed_) take_head();
  if (state != ByteSource::State::kOpen && !source_ended_) {
    source_ended_ = true;
    if (state == ByteSource::State::kFailed) say(source_->error());
    if (!reader_.failed()) reader_.finish();  // short of complete: an error naming where it stopped
  }
  if (reader_.failed() && !whole_) {
    // A file without a stream section is no error: it shows once it is whole.
    if (streamable_ == 0) streamable_ = int(declares_stream(bytes_));  // parsed once, when the JSON is all there
    const Streamable s = Streamable(streamable_);
    if (s == Streamable::kUnknown) streamable_ = 0;
    if (s == Streamable::kNo) note_ = name_ + " is not a streamable container (pmbuild --streamable makes one): shown once it arrived whole";
    else if ((s == Streamable::kYes || source_ended_) && !bytes_.empty())  // nothing came: the source says why
      say(reader_.error().substr(reader_.error().rfind("stream: ", 0) == 0 ? 8 : 0));  // pmview says "stream:" itself
  }
  if (head_ && reader_.drawable() && (reader_.version() != built_version_ || head_changed_) &&
      (built_ == 0 || t - last_build_ >= kRebuildSeconds || source_ended_ || head_changed_))
    build(t);
  if (source_ended_) {
    if (state == ByteSource::State::kDone) open_whole(t);
    ended_ = true;
  }
  return pending_ != nullptr;
}

void StreamModel::take_head() {
  if (reader_.json().empty() || reader_.bin_begin() == 0) return;
  if (head_size_ < 0) {
    // What of the BIN chunk the head scene reads, from the JSON: with the clips, and without them
    // (the JSON less its animations and the training poses that name them), which the 3.0 layout
    // lets come before the clips' keys: the model is drawn in its rest pose until they arrive.
    auto n = pm::scene_head_size(reader_.json());
    const auto doc = nlohmann::json::parse(reader_.json().begin(), reader_.json().end(), nullptr, false);
    if (!n || doc.is_discarded() || !doc.is_object()) {
      head_failed_ = true;
      say(name_ + ": " + (n ? "the JSON chunk is not a JSON object" : n.error().message));
      return;
    }
    head_size_ = int64_t(*n);
    if (doc.contains("animations")) {
      nlohmann::json rest = doc;
      rest.erase("animations");
      if (rest.contains("extensions") && rest["extensions"].is_object() && rest["extensions"].contains(pm::kExtensionName) &&
          rest["extensions"][pm::kExtensionName].is_object())
        rest["extensions"][pm::kExtensionName].erase("poses");
      auto r = pm::scene_head_size(rest.dump());
      if (r && *r < *n) rest_json_ = rest.dump(), rest_size_ = int64_t(*r);
    }
  }
  const uint64_t have = bytes_.size() - std::min<uint64_t>(bytes_.size(), reader_.bin_begin());
  const bool full = have >= uint64_t(head_size_);
  if (!full && (head_ || rest_json_.empty() || have < uint64_t(rest_size_))) return;
  const std::string_view json = full ? reader_.json() : std::string_view(rest_json_);
  auto s = pm::load_scene_head(json, bytes_.data() + reader_.bin_begin(), std::size_t(full ? head_size_ : rest_size_), name_, options_);
  if (!s) {
    head_failed_ = true;
    say(s.error().message);
    return;
  }
  head_ = std::move(*s);
  head_complete_ = full;
  head_changed_ = true;
}

void StreamModel::build(double t) {
  last_build_ = t;
  built_version_ = reader_.version();
  head_changed_ = false;
  auto c = pm::stream_container(*head_, reader_);
  if (!c) {
    say(c.error().message);
    return;
  }
  pending_ = std::make_unique<ViewModel>(std::move(*c), geomorph_seconds_);
  if (built_ == 0) first_time_ = t, first_bytes_ = bytes();
  ++built_;
  level_ = reader_.level();
}

void StreamModel::open_whole(double t) {
  const uint64_t size = total();
  if (size == 0 || bytes_.size() != size) {
    if (size != 0) say("the source ended after " + std::to_string(bytes_.size()) + " of " + std::to_string(size) + " bytes");
    return;
  }
  std::unique_ptr<ViewModel> m;
  auto c = pm::load_container_from_memory(bytes_.data(), bytes_.size(), name_, options_);
  std::string error;
  if (c) {
    m = std::make_unique<ViewModel>(std::move(*c), geomorph_seconds_);
  } else {
    error = c.error().message;
    auto s = pm::load_scene_from_memory(bytes_.data(), bytes_.size(), name_, options_);
    if (s && !pm::has_container_extension(*s)) m = std::make_unique<ViewModel>(std::move(*s));
  }
  if (!m) {
    say(built_ ? "the whole file does not open (" + error + "): the streamed level stays" : error);
    return;
  }
  if (built_ == 0) first_time_ = t, first_bytes_ = bytes();
  pending_ = std::move(m);
  ++built_;
  whole_ = true;
  max_level_ = level_ = pending_->max_level();
}

std::unique_ptr<ByteSource> open_source(const std::string& file, double bytes_per_s, double stall_timeout_s, std::string* error) {
  if (is_url(file)) {
    std::unique_ptr<ByteSource> s = http_source(file, stall_timeout_s);
    return bytes_per_s > 0 ? rate_capped(std::move(s), bytes_per_s) : std::move(s);
  }
  return file_source(file, bytes_per_s, error);
}

}  // namespace pmview
