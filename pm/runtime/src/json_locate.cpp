// A JSON skipper and member lookup over the text itself (json_locate.h).
#include "json_locate.h"

#include <cmath>
#include <cstdlib>
#include <sstream>

#include "pm/error.h"

namespace pm::detail {
namespace {

constexpr int kMaxDepth = 64;

template <class... Args>
[[noreturn]] void fail(const Args&... parts) {
  std::ostringstream s;
  s << "JSON: ";
  (s << ... << parts);
  throw Failure(s.str());
}

class Json {
 public:
  explicit Json(std::string_view s) : s_(s) {}

  std::size_t ws(std::size_t i) const {
    while (i < s_.size() && (s_[i] == ' ' || s_[i] == '\t' || s_[i] == '\n' || s_[i] == '\r')) ++i;
    return i;
  }
  // The end of the value at i (after whitespace).
  std::size_t skip(std::size_t i, int depth = 0) const {
    if (depth > kMaxDepth) fail("nested deeper than ", kMaxDepth);
    i = ws(i);
    if (i >= s_.size()) fail("ends inside a value");
    const char c = s_[i];
    if (c == '"') return string_end(i);
    if (c == '{' || c == '[') {
      const char close = c == '{' ? '}' : ']';
      i = ws(i + 1);
      if (i < s_.size() && s_[i] == close) return i + 1;
      for (;;) {
        if (c == '{') {
          i = ws(i);
          if (i >= s_.size() || s_[i] != '"') fail("expected a member name at ", i);
          i = ws(string_end(i));
          if (i >= s_.size() || s_[i] != ':') fail("expected ':' at ", i);
          ++i;
        }
        i = ws(skip(i, depth + 1));
        if (i >= s_.size()) fail("ends inside an ", c == '{' ? "object" : "array");
        if (s_[i] == close) return i + 1;
        if (s_[i] != ',') fail("expected ',' or '", close, "' at ", i);
        ++i;
      }
    }
    if (s_.compare(i, 4, "true") == 0 || s_.compare(i, 4, "null") == 0) return i + 4;
    if (s_.compare(i, 5, "false") == 0) return i + 5;
    std::size_t j = i;
    while (j < s_.size() && std::string_view("+-0123456789.eE").find(s_[j]) != std::string_view::npos) ++j;
    if (j == i) fail("unexpected '", c, "' at ", i);
    return j;
  }
  // The value of member `key` of the object at i, or npos. Keys with escapes never match.
  std::size_t member(std::size_t i, std::string_view key) const {
    i = ws(i);
    if (i >= s_.size() || s_[i] != '{') return std::string_view::npos;
    i = ws(i + 1);
    while (i < s_.size() && s_[i] == '"') {
      const std::size_t end = string_end(i);
      const std::string_view name = s_.substr(i + 1, end - i - 2);
      i = ws(end) + 1;  // ':' checked by skip() over the whole document
      if (name == key) return ws(i);
      i = ws(skip(i));
      if (i < s_.size() && s_[i] == ',') i = ws(i + 1);
    }
    return std::string_view::npos;
  }
  std::size_t element(std::size_t i, uint64_t n) const {
    i = ws(i);
    if (i >= s_.size() || s_[i] != '[') return std::string_view::npos;
    i = ws(i + 1);
    for (uint64_t k = 0; i < s_.size() && s_[i] != ']'; ++k) {
      if (k == n) return i;
      i = ws(skip(i));
      if (i < s_.size() && s_[i] == ',') i = ws(i + 1);
    }
    return std::string_view::npos;
  }
  // A non-negative integer below 2^53 at i.
  uint64_t integer(std::size_t i, const char* what) const {
    if (i == std::string_view::npos) fail(what, ": missing");
    const std::size_t end = skip(i);
    const std::string text(s_.substr(i, end - i));
    char* stop = nullptr;
    const double v = std::strtod(text.c_str(), &stop);
    if (stop != text.c_str() + text.size() || !std::isfinite(v) || v < 0 || v != std::floor(v) || v > 9007199254740992.0)
      fail(what, ": '", text, "' is not a non-negative integer");
    return uint64_t(v);
  }
  std::string_view string(std::size_t i, const char* what) const {
    if (i == std::string_view::npos || s_[i] != '"') fail(what, ": missing or not a string");
    return s_.substr(i + 1, string_end(i) - i - 2);
  }

 private:
  std::size_t string_end(std::size_t i) const {
    for (++i; i < s_.size(); ++i) {
      if (s_[i] == '\\') ++i;
      else if (s_[i] == '"') return i + 1;
      else if (static_cast<unsigned char>(s_[i]) < 0x20) fail("control character in a string at ", i);
    }
    fail("ends inside a string");
  }
  std::string_view s_;
};

}  // namespace

StreamLocation locate_stream(std::string_view text) {
  const Json j(text);
  const std::size_t end = j.ws(j.skip(0));
  if (end != text.size() && text.find_first_not_of('\0', end) != std::string_view::npos)
    fail("text after the document at ", end);
  const std::size_t root = j.ws(0);
  const std::size_t ext = j.member(j.member(root, "extensions"), "SKELPM_progressive_mesh");
  if (ext == std::string_view::npos) fail("no extensions.SKELPM_progressive_mesh: not a skelpm container");
  const std::string_view version = j.string(j.member(ext, "version"), "SKELPM_progressive_mesh.version");
  if (version.substr(0, 2) != "3.")
    fail("SKELPM_progressive_mesh.version ", version, " is not streamable (3.x is; pmbuild --streamable writes it)");
  const std::size_t views = j.member(ext, "stream");
  StreamLocation at;
  for (int k = 0; k < 2; ++k) {
    const uint64_t view = j.integer(j.element(views, uint64_t(k)), "SKELPM_progressive_mesh.stream[k] (two bufferViews)");
    const std::size_t v = j.element(j.member(root, "bufferViews"), view);
    if (v == std::string_view::npos) fail("SKELPM_progressive_mesh.stream: bufferView ", view, " out of range");
    if (j.integer(j.member(v, "buffer"), "the stream's bufferView.buffer") != 0)
      fail("the stream's bufferView is not in the GLB's BIN chunk (buffer 0)");
    const std::size_t off = j.member(v, "byteOffset");
    at.offset[k] = off == std::string_view::npos ? 0 : j.integer(off, "the stream's bufferView.byteOffset");
    at.length[k] = j.integer(j.member(v, "byteLength"), "the stream's bufferView.byteLength");
  }
  if (j.element(views, 2) != std::string_view::npos) fail("SKELPM_progressive_mesh.stream: more than two bufferViews");
  if (at.offset[0] + at.length[0] > at.offset[1]) fail("SKELPM_progressive_mesh.stream: the splits' view starts before the base meshes' ends");
  return at;
}

}  // namespace pm::detail
