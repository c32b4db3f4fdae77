// A model as its bytes arrive (pmview --stream, pmview http://...): a ByteSource read by stream
// time, fed to pm::StreamReader. Once the head is in (the JSON and every bufferView of the BIN
// chunk but the stream's, the PM primitives' and the images': pm::scene_head_size), the scene
// comes from pm::load_scene_head: first without its clips when their keys come later (as in the
// 3.0 layout; the rest pose is drawn until they arrive), then with them. From the first drawable
// level on, a ViewModel is built from pm::stream_container (the head scene + the reader's
// snapshots) whenever the reader's version or the head changed, at most every kRebuildSeconds of
// stream time and always when the stream ends. Once every byte of the file arrived, the file is
// opened whole (as `pmview FILE` does: images and all), so the last model is exactly what a full
// load gives. A damaged or truncated stream keeps its last valid level and says why in message().
#pragma once
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "byte_source.h"
#include "pm/gltf_import.h"
#include "pm/stream_reader.h"
#include "view_model.h"

namespace pmview {

class StreamModel {
 public:
  static constexpr double kRebuildSeconds = 0.1;

  StreamModel(std::unique_ptr<ByteSource> source, std::string name, float geomorph_seconds,
              const pm::LoadOptions& options = {});

  // Takes what arrived by stream time t (seconds since the stream started); true when a new model
  // is ready for take_model().
  bool update(double t);
  std::unique_ptr<ViewModel> take_model() { return std::move(pending_); }

  bool ended() const { return ended_; }            // nothing more will arrive or change
  bool drawable() const { return built_ > 0; }     // a model was built (taken or not)
  bool whole() const { return whole_; }            // the last model is the whole file's
  uint64_t bytes() const { return uint64_t(bytes_.size()); }
  uint64_t total() const;                          // the GLB header's length, else the source's size, else 0
  std::size_t level() const;                       // model level of the last model built
  std::size_t max_level() const;                   // declared by the stream (0 before its header)
  std::size_t builds() const { return built_; }
  // When the first model was built: stream time and bytes received (-1 / 0 before).
  double first_time() const { return first_time_; }
  uint64_t first_bytes() const { return first_bytes_; }
  // Why the stream stopped short or failed (the reader's or the source's error, a timeout); empty
  // while all is well. note(): what is worth saying otherwise (a file that is not streamable).
  const std::string& message() const { return message_; }
  const std::string& note() const { return note_; }
  const pm::StreamReader& reader() const { return reader_; }
  bool real_time() const { return source_->real_time(); }
  // The models built so far have their clips (false while the rest pose is drawn before the
  // clips' keys arrived).
  bool clips_arrived() const { return whole_ || head_complete_; }  // HTTP: bytes arrive by the wall clock
  // The head scene with its clips once it is all in (a streamable container), else null.
  const pm::Scene* complete_head() const { return head_complete_ && head_ ? &*head_ : nullptr; }

 private:
  void take_head();
  void build(double t);
  void open_whole(double t);
  void say(const std::string& m);

  std::unique_ptr<ByteSource> source_;
  std::string name_;
  float geomorph_seconds_;
  pm::LoadOptions options_;
  pm::StreamReader reader_;
  std::vector<uint8_t> bytes_;  // every byte so far (the head is read from it, and the whole file at the end)
  std::optional<pm::Scene> head_;
  std::unique_ptr<ViewModel> pending_;
  bool ended_ = false, source_ended_ = false, whole_ = false, head_failed_ = false;
  uint64_t built_version_ = 0;
  std::size_t built_ = 0, level_ = 0, max_level_ = 0;
  double last_build_ = -1e9, first_time_ = -1;
  uint64_t first_bytes_ = 0;
  int64_t head_size_ = -1;  // the BIN bytes the head scene needs (pm::scene_head_size), -1 before the JSON
  std::string rest_json_;   // the JSON without its animations (empty: no such step), and what it needs
  int64_t rest_size_ = -1;
  bool head_complete_ = false, head_changed_ = false;
  int streamable_ = 0;  // whether the JSON declares a stream section: 0 not known yet, 1 yes, 2 no
  std::string message_, note_;
};

// The source pmview --stream / a URL reads: a URL through HTTP (rate-capped when bytes_per_s > 0),
// else the file at bytes_per_s. Null with *error when it cannot be opened.
std::unique_ptr<ByteSource> open_source(const std::string& file, double bytes_per_s, double stall_timeout_s, std::string* error);

}  // namespace pmview
