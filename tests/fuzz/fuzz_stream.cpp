// libFuzzer target: pm::StreamReader (format 3.0's streaming reader) on arbitrary bytes, fed in
// chunks whose sizes the first byte seeds, both as a .glb and as a bare stream section. At every
// step the level only grows, and once drawable every domain's snapshot passes validate(); at the
// end a stream is complete exactly when it has no error, and a complete one gives its domains or
// an error, never a crash, a hang or an allocation the bytes did not pay for.
#include <cstddef>
#include <cstdint>

#include "pm/stream_reader.h"

namespace {

void run(const uint8_t* data, size_t size, pm::StreamReader::Input input, uint32_t seed) {
  pm::StreamLimits limits;
  limits.max_record_bytes = 1u << 20;
  pm::StreamReader r(input, limits);
  std::size_t level = 0;
  uint64_t version = 0;
  for (size_t at = 0; at < size;) {
    seed = seed * 1103515245u + 12345u;
    const size_t n = std::min<size_t>(size - at, 1 + (seed >> 16) % 64);
    const bool ok = r.feed(data + at, n);
    at += n;
    if (r.level() < level) __builtin_trap();
    level = r.level();
    if (r.drawable() && r.version() != version)
      for (std::size_t d = 0; d < r.domains().size(); ++d)
        if (!pm::validate(r.snapshot(d))) __builtin_trap();
    version = r.version();
    if (!ok) {
      if (r.error().empty()) __builtin_trap();
      return;
    }
  }
  const bool complete = r.finish();
  if (complete != r.error().empty()) __builtin_trap();
  if (complete) (void)r.domains_complete();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const uint32_t seed = data[0];
  run(data + 1, size - 1, pm::StreamReader::Input::kGlb, seed);
  run(data + 1, size - 1, pm::StreamReader::Input::kSection, seed);
  return 0;
}
