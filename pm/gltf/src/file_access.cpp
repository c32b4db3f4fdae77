// File access for untrusted input (pm/file_access.h). Files are opened without blocking and
// checked with fstat on the open descriptor, so a FIFO cannot hang the open and a file swapped
// after the check is not the one read.
#include "pm/file_access.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

namespace pm {
namespace {

namespace fs = std::filesystem;

[[noreturn]] void fail(const std::string& message) { throw Failure(message); }

// Closes on scope exit.
struct Fd {
  int fd = -1;
  ~Fd() {
    if (fd >= 0) close(fd);
  }
};

const char* kind_of(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISFIFO(mode)) return "a FIFO (named pipe)";
  if (S_ISSOCK(mode)) return "a socket";
  if (S_ISCHR(mode) || S_ISBLK(mode)) return "a device";
  return "not a regular file";
}

// Opens `path` for reading if it is a regular file; returns its size. Messages name no path.
uint64_t open_regular(const std::string& path, Fd& f) {
  f.fd = open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
  if (f.fd < 0) fail(std::string("cannot open (") + std::strerror(errno) + ")");
  struct stat st {};
  if (fstat(f.fd, &st) != 0) fail(std::string("cannot stat (") + std::strerror(errno) + ")");
  if (!S_ISREG(st.st_mode)) fail(std::string("is ") + kind_of(st.st_mode) + ", not a regular file");
  const int flags = fcntl(f.fd, F_GETFL);
  if (flags >= 0) fcntl(f.fd, F_SETFL, flags & ~O_NONBLOCK);
  return uint64_t(st.st_size);
}

void read_exactly(int fd, unsigned char* out, uint64_t bytes) {
  while (bytes > 0) {
    const ssize_t n = read(fd, out, size_t(std::min<uint64_t>(bytes, uint64_t(1) << 30)));
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) fail(std::string("read failed (") + std::strerror(errno) + ")");
    if (n == 0) fail("file shrank while it was read");
    out += n;
    bytes -= uint64_t(n);
  }
}

// True when `path` (a real path) is `folder` or lies below it.
bool inside(const fs::path& path, const fs::path& folder) {
  auto p = path.begin();
  for (auto f = folder.begin(); f != folder.end(); ++f, ++p)
    if (p == path.end() || *p != *f) return false;
  return true;
}

int hex(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

}  // namespace

Expected<std::vector<unsigned char>> read_input_file(const std::string& path, std::uint64_t max_bytes) {
  try {
    Fd f;
    const uint64_t size = open_regular(path, f);
    if (size > max_bytes)
      fail("file size " + std::to_string(size) + " is over the memory budget (" + std::to_string(max_bytes) +
           " bytes)");
    std::vector<unsigned char> bytes(size);
    read_exactly(f.fd, bytes.data(), size);
    return bytes;
  } catch (const std::bad_alloc&) {
    return Error{path + ": out of memory"};
  } catch (const std::exception& e) {
    return Error{path + ": " + e.what()};
  }
}

std::string decode_uri(const std::string& uri) {
  std::string out;
  for (std::size_t i = 0; i < uri.size(); ++i) {
    if (uri[i] == '+') {
      out += ' ';
    } else if (uri[i] == '%') {
      const int hi = i + 2 < uri.size() ? hex(uri[i + 1]) : -1, lo = i + 2 < uri.size() ? hex(uri[i + 2]) : -1;
      if (hi < 0 || lo < 0) fail("'%' not followed by two hex digits");
      out += char(hi * 16 + lo);
      i += 2;
    } else {
      out += uri[i];
    }
  }
  if (out.find('\0') != std::string::npos) fail("decodes to a NUL byte");
  return out;
}

InputFolder::InputFolder(const std::string& folder) {
  if (folder.empty()) return;
  std::error_code ec;
  folder_ = fs::canonical(folder, ec).string();
  if (ec) fail(folder + ": cannot resolve the input's folder (" + ec.message() + ")");
}

std::string InputFolder::resolve(const std::string& uri, bool missing_ok) const {
  if (folder_.empty()) fail("external file, not read for in-memory input");
  const std::string path = decode_uri(uri);
  if (path.empty()) fail("empty uri");
  if (path[0] == '/') fail("absolute path; only files inside the input's folder are read");
  const std::size_t colon = path.find(':'), slash = path.find('/');
  if (colon != std::string::npos && (slash == std::string::npos || colon < slash))
    fail("names a scheme or drive ('" + path.substr(0, colon + 1) + "'); only relative paths are read");
  std::error_code ec;
  const fs::path real = fs::canonical(fs::path(folder_) / path, ec);
  if (ec) {
    // A missing file is only worth resolving lexically: it must not name a place outside either.
    const fs::path lexical = (fs::path(folder_) / path).lexically_normal();
    if (!inside(lexical, folder_)) fail("leaves the input's folder");
    if (missing_ok && (ec == std::errc::no_such_file_or_directory)) return "";
    fail("cannot be resolved in the input's folder (" + ec.message() + ")");
  }
  if (!inside(real, folder_)) fail("leaves the input's folder");
  return real.string();
}

std::string InputFolder::regular_file_inside(const std::string& path) const {
  if (folder_.empty()) fail("no folder to resolve a path in");
  struct stat st {};
  if (lstat(path.c_str(), &st) != 0) fail(std::string("cannot stat (") + std::strerror(errno) + ")");
  const std::string what = S_ISLNK(st.st_mode) ? "is a symlink " : "";
  std::error_code ec;
  const fs::path real = fs::canonical(path, ec);
  if (ec) fail((what.empty() ? "cannot be resolved (" : what + "that cannot be resolved (") + ec.message() + ")");
  if (!inside(real, folder_)) fail((what.empty() ? "leads" : what + "leading") + " outside the folder " + folder_);
  if (stat(real.c_str(), &st) != 0) fail(std::string("cannot stat (") + std::strerror(errno) + ")");
  if (!S_ISREG(st.st_mode)) fail(std::string("is ") + kind_of(st.st_mode) + ", not a regular file");
  return real.string();
}

std::vector<unsigned char> InputFolder::read_prefix(const std::string& path, std::uint64_t bytes) {
  Fd f;
  const uint64_t size = open_regular(path, f);
  if (size < bytes)
    fail("the file has " + std::to_string(size) + " bytes, the document declares " + std::to_string(bytes));
  std::vector<unsigned char> out(bytes);
  read_exactly(f.fd, out.data(), bytes);
  return out;
}

}  // namespace pm
