#include "byte_source.h"

#include <curl/curl.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <thread>

namespace pmview {
namespace {

// Bytes due by stream time t at `rate` (rate 0: no cap).
uint64_t due(double rate, double t) {
  if (rate <= 0) return UINT64_MAX;
  const double n = std::floor(rate * std::max(t, 0.0));
  return n >= 1.8e19 ? UINT64_MAX : uint64_t(n);
}

class FileSource final : public ByteSource {
 public:
  FileSource(std::ifstream in, uint64_t size, double rate) : in_(std::move(in)), size_(size), rate_(rate) {}
  State read(double t, std::vector<uint8_t>* out) override {
    if (!error_.empty()) return State::kFailed;
    const uint64_t until = std::min(size_, due(rate_, t));
    if (until > pos_) {
      const std::size_t n = std::size_t(until - pos_), at = out->size();
      out->resize(at + n);
      if (!in_.read(reinterpret_cast<char*>(out->data() + at), std::streamsize(n))) {
        out->resize(at + std::size_t(std::max<std::streamsize>(in_.gcount(), 0)));
        pos_ += out->size() - at;
        error_ = "the file ended after " + std::to_string(pos_) + " of " + std::to_string(size_) + " bytes (it shrank while read)";
        return State::kFailed;
      }
      pos_ = until;
    }
    return pos_ == size_ ? State::kDone : State::kOpen;
  }
  uint64_t size() const override { return size_; }
  std::string error() const override { return error_; }

 private:
  std::ifstream in_;
  uint64_t size_, pos_ = 0;
  double rate_;
  std::string error_;
};

class CappedSource final : public ByteSource {
 public:
  CappedSource(std::unique_ptr<ByteSource> inner, double rate) : inner_(std::move(inner)), rate_(rate) {}
  State read(double t, std::vector<uint8_t>* out) override {
    if (inner_state_ == State::kOpen) inner_state_ = inner_->read(t, &held_);
    const uint64_t until = due(rate_, t);
    if (until > given_ && pos_ < held_.size()) {
      const std::size_t n = std::size_t(std::min<uint64_t>(until - given_, held_.size() - pos_));
      out->insert(out->end(), held_.begin() + std::ptrdiff_t(pos_), held_.begin() + std::ptrdiff_t(pos_ + n));
      pos_ += n, given_ += n;
      if (pos_ == held_.size() || pos_ > (1u << 20)) held_.erase(held_.begin(), held_.begin() + std::ptrdiff_t(pos_)), pos_ = 0;
    }
    if (pos_ < held_.size()) return State::kOpen;  // what arrived is handed out first, then the end (or the failure)
    return inner_state_;
  }
  uint64_t size() const override { return inner_->size(); }
  std::string error() const override { return inner_->error(); }
  bool real_time() const override { return inner_->real_time(); }

 private:
  std::unique_ptr<ByteSource> inner_;
  double rate_;
  State inner_state_ = State::kOpen;
  std::vector<uint8_t> held_;  // arrived, not handed out yet: held_[pos_..]
  std::size_t pos_ = 0;
  uint64_t given_ = 0;
};

// libcurl's easy interface on a thread: the write callback appends to a buffer read() swaps out.
class HttpSource final : public ByteSource {
 public:
  HttpSource(std::string url, double timeout_s) : url_(std::move(url)), timeout_s_(timeout_s) {
    static std::once_flag once;
    std::call_once(once, [] { curl_global_init(CURL_GLOBAL_DEFAULT); });
    thread_ = std::thread([this] { run(); });
  }
  ~HttpSource() override {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }
  State read(double, std::vector<uint8_t>* out) override {
    std::lock_guard<std::mutex> lock(m_);
    out->insert(out->end(), buffer_.begin(), buffer_.end());
    buffer_.clear();
    return state_;
  }
  uint64_t size() const override { return length_; }
  std::string error() const override {
    std::lock_guard<std::mutex> lock(m_);
    return error_;
  }
  bool real_time() const override { return true; }

 private:
  static std::size_t on_write(char* data, std::size_t size, std::size_t n, void* user) {
    auto* self = static_cast<HttpSource*>(user);
    if (self->stop_) return 0;  // aborts the transfer
    if (self->length_ == 0) {
      curl_off_t length = -1;
      if (curl_easy_getinfo(self->curl_, CURLINFO_CONTENT_LENGTH_DOWNLOAD_T, &length) == CURLE_OK && length > 0)
        self->length_ = uint64_t(length);
    }
    if (size * n != 0) self->last_byte_ = std::chrono::steady_clock::now();
    std::lock_guard<std::mutex> lock(self->m_);
    self->buffer_.insert(self->buffer_.end(), data, data + size * n);
    self->received_ += size * n;
    return size * n;
  }
  // Called at least once a second while the transfer idles: no byte for the timeout ends it.
  static int on_progress(void* user, curl_off_t, curl_off_t, curl_off_t, curl_off_t) {
    auto* self = static_cast<HttpSource*>(user);
    if (self->stop_) return 1;
    const double idle = std::chrono::duration<double>(std::chrono::steady_clock::now() - self->last_byte_).count();
    if (idle >= self->timeout_s_) {
      self->stalled_ = true;
      return 1;
    }
    return 0;
  }

  void run() {
    curl_ = curl_easy_init();
    if (!curl_) {
      finish(State::kFailed, "cannot start libcurl");
      return;
    }
    char message[CURL_ERROR_SIZE] = {0};
    const long stall = std::max(1L, long(std::ceil(timeout_s_)));
    curl_easy_setopt(curl_, CURLOPT_URL, url_.c_str());
    curl_easy_setopt(curl_, CURLOPT_PROTOCOLS_STR, "http,https");
    curl_easy_setopt(curl_, CURLOPT_HTTP_VERSION, CURL_HTTP_VERSION_1_1);
    curl_easy_setopt(curl_, CURLOPT_FAILONERROR, 1L);  // 4xx/5xx: an error, not a body to parse
    curl_easy_setopt(curl_, CURLOPT_ERRORBUFFER, message);
    curl_easy_setopt(curl_, CURLOPT_NOSIGNAL, 1L);
    curl_easy_setopt(curl_, CURLOPT_CONNECTTIMEOUT, stall);
    // A server that stops sending: no byte for the timeout ends the transfer (on_progress; curl's
    // LOW_SPEED_TIME averages over seconds of what came before, so a burst then silence would
    // take several seconds more to notice).
    last_byte_ = std::chrono::steady_clock::now();
    curl_easy_setopt(curl_, CURLOPT_WRITEFUNCTION, &HttpSource::on_write);
    curl_easy_setopt(curl_, CURLOPT_WRITEDATA, this);
    curl_easy_setopt(curl_, CURLOPT_NOPROGRESS, 0L);
    curl_easy_setopt(curl_, CURLOPT_XFERINFOFUNCTION, &HttpSource::on_progress);
    curl_easy_setopt(curl_, CURLOPT_XFERINFODATA, this);
    curl_easy_setopt(curl_, CURLOPT_USERAGENT, "pmview");
    const CURLcode rc = curl_easy_perform(curl_);
    std::string error;
    if (stalled_ || rc == CURLE_OPERATION_TIMEDOUT) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "the stream stopped: no byte for %g s (after %llu bytes)", timeout_s_,
                    static_cast<unsigned long long>(received_));
      error = buf;
    } else if (rc != CURLE_OK) {
      error = url_ + ": " + (message[0] ? std::string(message) : std::string(curl_easy_strerror(rc)));
    }
    curl_easy_cleanup(curl_);
    curl_ = nullptr;
    finish(rc == CURLE_OK ? State::kDone : State::kFailed, error);
  }

  void finish(State s, const std::string& error) {
    std::lock_guard<std::mutex> lock(m_);
    state_ = s;
    error_ = error;
  }

  std::string url_;
  double timeout_s_;
  CURL* curl_ = nullptr;  // the thread's
  std::atomic<bool> stop_{false};
  bool stalled_ = false;                               // the thread's
  std::chrono::steady_clock::time_point last_byte_;  // the thread's
  std::atomic<uint64_t> length_{0};
  uint64_t received_ = 0;  // under m_
  mutable std::mutex m_;
  std::vector<uint8_t> buffer_;
  State state_ = State::kOpen;
  std::string error_;
  std::thread thread_;
};

}  // namespace

bool is_url(const std::string& s) { return s.rfind("http://", 0) == 0 || s.rfind("https://", 0) == 0; }

std::unique_ptr<ByteSource> file_source(const std::string& path, double bytes_per_s, std::string* error) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) {
    *error = "cannot open " + path;
    return nullptr;
  }
  const std::streamoff size = in.tellg();
  in.seekg(0);
  if (size < 0 || !in) {
    *error = "cannot read " + path;
    return nullptr;
  }
  return std::make_unique<FileSource>(std::move(in), uint64_t(size), bytes_per_s);
}

std::unique_ptr<ByteSource> http_source(const std::string& url, double stall_timeout_s) {
  return std::make_unique<HttpSource>(url, stall_timeout_s);
}

std::unique_ptr<ByteSource> rate_capped(std::unique_ptr<ByteSource> inner, double bytes_per_s) {
  return std::make_unique<CappedSource>(std::move(inner), bytes_per_s);
}

}  // namespace pmview
