// Error values for untrusted input. Library entry points that read files or streams return
// Expected<T>; they never abort on bad data.
#pragma once
#include <stdexcept>
#include <string>
#include <utility>
#include <variant>

namespace pm {

// An error with a message that names the problem (and, where known, the file and field).
struct Error {
  std::string message;
};

// Thrown inside the library and caught at public entry points, which turn it into an Expected.
class Failure : public std::runtime_error {
 public:
  explicit Failure(const std::string& message) : std::runtime_error(message) {}
};

template <class T>
class Expected {
 public:
  Expected(T value) : v_(std::move(value)) {}
  Expected(Error error) : v_(std::move(error)) {}
  explicit operator bool() const { return v_.index() == 0; }
  bool ok() const { return v_.index() == 0; }
  T& value() { return std::get<0>(v_); }
  const T& value() const { return std::get<0>(v_); }
  T& operator*() { return value(); }
  const T& operator*() const { return value(); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  const Error& error() const { return std::get<1>(v_); }

 private:
  std::variant<T, Error> v_;
};

}  // namespace pm
