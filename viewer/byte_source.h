// Where a streamed file's bytes come from (pmview --stream, pmview http://...): a file handed out
// at a rate by stream time, an HTTP/1.1 GET read as its chunks arrive (libcurl on a thread of its
// own), and a cap on the rate of either. StreamModel (stream_model.h) reads from one per frame.
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace pmview {

class ByteSource {
 public:
  enum class State {
    kOpen,    // more may come
    kDone,    // every byte arrived (for HTTP: the server ended the response)
    kFailed,  // stopped: error() says why (a timeout, a refused connection, an HTTP error)
  };
  virtual ~ByteSource() = default;
  // Appends the bytes that arrived by stream time `t` (seconds since the stream started) and were
  // not handed out yet to *out; never blocks. A source that arrives in real time (HTTP) hands out
  // what it has, whatever `t` says.
  virtual State read(double t, std::vector<uint8_t>* out) = 0;
  // The whole size when known (the file's, an HTTP Content-Length), else 0.
  virtual uint64_t size() const = 0;
  virtual std::string error() const = 0;
  // True when bytes arrive by the wall clock (HTTP), not by the stream time given to read().
  virtual bool real_time() const { return false; }
};

// True for "http://..." and "https://..." (what http_source opens).
bool is_url(const std::string& s);

// FILE as if it arrived at `bytes_per_s` from stream time 0 (floor(rate * t) bytes by time t;
// rate 0: all at once). Null with *error when the file cannot be opened.
std::unique_ptr<ByteSource> file_source(const std::string& path, double bytes_per_s, std::string* error);

// An HTTP/1.1 GET of `url` on a thread of its own, started here. `stall_timeout_s`: the stream
// fails when no byte arrived for that long (a server that stops sending; also the connect timeout).
std::unique_ptr<ByteSource> http_source(const std::string& url, double stall_timeout_s);

// At most floor(bytes_per_s * t) bytes of `inner` by stream time t.
std::unique_ptr<ByteSource> rate_capped(std::unique_ptr<ByteSource> inner, double bytes_per_s);

}  // namespace pmview
