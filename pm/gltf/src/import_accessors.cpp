// Reading accessors (see import_internal.h): tinygltf checks the document's structure but not its
// ranges, so every index, offset, stride and count is checked here before it is used, and every
// array charged against the memory budget before it is allocated.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>
#include <type_traits>

#include "import_internal.h"

namespace pm::importer {
namespace {

int component_size(int component) {
  switch (component) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return 2;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT: return 4;
    default: return 0;
  }
}

std::string format_name(Format f) {
  std::string base;
  switch (f.component) {
    case TINYGLTF_COMPONENT_TYPE_BYTE: base = "BYTE"; break;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: base = "UNSIGNED_BYTE"; break;
    case TINYGLTF_COMPONENT_TYPE_SHORT: base = "SHORT"; break;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: base = "UNSIGNED_SHORT"; break;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: base = "UNSIGNED_INT"; break;
    case TINYGLTF_COMPONENT_TYPE_FLOAT: base = "FLOAT"; break;
    default: base = "component type " + std::to_string(f.component);
  }
  return f.normalized ? "normalized " + base : base;
}

// Calls f with a value of the C++ type that stores `component` (FLOAT for any other: the
// formats are checked before), so that a loop over an accessor's values is compiled per type.
template <class F>
decltype(auto) with_component_type(int component, F&& f) {
  switch (component) {
    case TINYGLTF_COMPONENT_TYPE_BYTE: return f(int8_t{});
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return f(uint8_t{});
    case TINYGLTF_COMPONENT_TYPE_SHORT: return f(int16_t{});
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return f(uint16_t{});
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: return f(uint32_t{});
    default: return f(float{});
  }
}

// One component stored as C, as a double, with the glTF normalisation rules (signed:
// max(c / max, -1); UNSIGNED_INT and FLOAT are never normalised).
template <class C>
double load_as(const unsigned char* p, bool normalized) {
  C v;
  std::memcpy(&v, p, sizeof v);
  if constexpr (std::is_same_v<C, int8_t>) return normalized ? std::max(v / 127.0, -1.0) : v;
  else if constexpr (std::is_same_v<C, uint8_t>) return normalized ? v / 255.0 : v;
  else if constexpr (std::is_same_v<C, int16_t>) return normalized ? std::max(v / 32767.0, -1.0) : v;
  else if constexpr (std::is_same_v<C, uint16_t>) return normalized ? v / 65535.0 : v;
  else return v;
}

// a + b <= limit without overflow.
bool fits(uint64_t a, uint64_t b, uint64_t limit) { return a <= limit && b <= limit - a; }

// Start of bufferView `index`, checked to lie inside its buffer.
const unsigned char* view_bytes(const tinygltf::Model& m, int index, const std::string& label) {
  if (index < 0 || size_t(index) >= m.bufferViews.size())
    fail(label + ": bufferView " + std::to_string(index) + " does not exist");
  const tinygltf::BufferView& view = m.bufferViews[size_t(index)];
  if (view.buffer < 0 || size_t(view.buffer) >= m.buffers.size())
    fail(label + ": bufferView " + std::to_string(index) + " names buffer " + std::to_string(view.buffer) +
         ", which does not exist");
  const tinygltf::Buffer& buffer = m.buffers[size_t(view.buffer)];
  if (!fits(view.byteOffset, view.byteLength, buffer.data.size()))
    fail(label + ": bufferView " + std::to_string(index) + " (offset " + std::to_string(view.byteOffset) +
         ", length " + std::to_string(view.byteLength) + ") runs past buffer " + std::to_string(view.buffer) +
         " (" + std::to_string(buffer.data.size()) + " bytes)");
  return buffer.data.data() + view.byteOffset;
}

const unsigned char* sparse_bytes(const tinygltf::Model& m, int view_index, int offset, uint64_t bytes,
                                  const std::string& label) {
  const unsigned char* base = view_bytes(m, view_index, label);
  const tinygltf::BufferView& view = m.bufferViews[size_t(view_index)];
  if (offset < 0 || !fits(uint64_t(offset), bytes, view.byteLength))
    fail(label + ": byteOffset " + std::to_string(offset) + " + " + std::to_string(bytes) +
         " bytes run past bufferView " + std::to_string(view_index));
  return base + offset;
}

// Accessor `index`, checked to exist, to be of `type` and stored in one of `formats`.
const tinygltf::Accessor& checked_accessor(const tinygltf::Model& m, int index, int type,
                                           std::initializer_list<Format> formats, const std::string& what,
                                           const std::string& label) {
  if (index < 0 || size_t(index) >= m.accessors.size())
    fail(what + ": accessor " + std::to_string(index) + " does not exist");
  const tinygltf::Accessor& a = m.accessors[size_t(index)];
  if (a.type != type) fail(label + ": type is " + type_name(a.type) + ", expected " + type_name(type));
  const Format format{a.componentType, a.normalized};
  bool allowed = false;
  std::string expected;
  for (Format f : formats) {
    allowed |= f.component == format.component && f.normalized == format.normalized;
    expected += (expected.empty() ? "" : " or ") + format_name(f);
  }
  if (!allowed) fail(label + ": stored as " + format_name(format) + ", expected " + expected);
  return a;
}

// Where an accessor's elements lie: its first element (null without a bufferView or elements),
// and the distance between elements.
struct Placement {
  const unsigned char* base = nullptr;
  uint64_t stride = 0;
};

// The accessor must fit its bufferView before its array is allocated: a tiny file must not make
// us zero gigabytes only to find that out.
Placement place(const tinygltf::Model& m, const tinygltf::Accessor& a, uint64_t elem, const std::string& label) {
  Placement out{nullptr, elem};
  if (a.bufferView >= 0 && a.count > 0) {
    out.base = view_bytes(m, a.bufferView, label);
    const tinygltf::BufferView& view = m.bufferViews[size_t(a.bufferView)];
    out.stride = view.byteStride ? uint64_t(view.byteStride) : elem;
    if (out.stride < elem)
      fail(label + ": byteStride " + std::to_string(out.stride) + " is smaller than an element (" +
           std::to_string(elem) + " bytes)");
    const uint64_t span = (a.count - 1) * out.stride;  // count is budget-bounded: no overflow
    if (!fits(a.byteOffset, span, view.byteLength) || !fits(a.byteOffset + span, elem, view.byteLength))
      fail(label + ": byteOffset " + std::to_string(a.byteOffset) + " + " + std::to_string(a.count) +
           " elements of stride " + std::to_string(out.stride) + " run past bufferView " +
           std::to_string(a.bufferView) + " (" + std::to_string(view.byteLength) + " bytes)");
  } else if (a.bufferView < -1) {
    fail(label + ": bufferView " + std::to_string(a.bufferView) + " does not exist");
  }
  return out;
}

// Sparse substitution: each listed element of accessor `a` (elements of `elem` bytes) goes
// through `store(element, bytes)`.
template <class Store>
void read_sparse(const tinygltf::Model& m, const tinygltf::Accessor& a, uint64_t elem, const std::string& label,
                 Store& store) {
  const auto& s = a.sparse;
  if (s.count < 1 || uint64_t(s.count) > a.count)
    fail(label + ": sparse count " + std::to_string(s.count) + " is not in 1.." + std::to_string(a.count));
  const Format index_format{s.indices.componentType, false};
  if (index_format.component != kUByte.component && index_format.component != kUShort.component &&
      index_format.component != kUInt.component)
    fail(label + ": sparse indices stored as " + format_name(index_format) +
         ", expected UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT");
  const uint64_t isize = uint64_t(component_size(index_format.component));
  const unsigned char* indices =
      sparse_bytes(m, s.indices.bufferView, s.indices.byteOffset, uint64_t(s.count) * isize, label + " sparse indices");
  const unsigned char* values =
      sparse_bytes(m, s.values.bufferView, s.values.byteOffset, uint64_t(s.count) * elem, label + " sparse values");
  with_component_type(index_format.component, [&](auto stored) {
    for (uint64_t k = 0; k < uint64_t(s.count); ++k) {
      const uint64_t target = uint64_t(load_as<decltype(stored)>(indices + k * isize, false));
      if (target >= a.count)
        fail(label + ": sparse index " + std::to_string(target) + " is past the accessor count " +
             std::to_string(a.count));
      store(size_t(target), values + k * elem);
    }
    return 0;
  });
}

}  // namespace

std::string num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

void charge(ImportContext& ctx, uint64_t bytes, const std::string& what) {
  if (bytes > ctx.budget_left)
    fail(what + " needs " + std::to_string(bytes) + " bytes, over the memory budget (" +
         std::to_string(ctx.budget_left) + " bytes left)");
  ctx.budget_left -= bytes;
}

int type_components(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR: return 1;
    case TINYGLTF_TYPE_VEC2: return 2;
    case TINYGLTF_TYPE_VEC3: return 3;
    case TINYGLTF_TYPE_VEC4: return 4;
    case TINYGLTF_TYPE_MAT4: return 16;
    default: return 0;  // MAT2/MAT3 are never read here (and would need column padding)
  }
}

std::string type_name(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR: return "SCALAR";
    case TINYGLTF_TYPE_VEC2: return "VEC2";
    case TINYGLTF_TYPE_VEC3: return "VEC3";
    case TINYGLTF_TYPE_VEC4: return "VEC4";
    case TINYGLTF_TYPE_MAT2: return "MAT2";
    case TINYGLTF_TYPE_MAT3: return "MAT3";
    case TINYGLTF_TYPE_MAT4: return "MAT4";
    default: return "type " + std::to_string(type);
  }
}

template <class T>
std::vector<T> read(ImportContext& ctx, int index, int type, std::initializer_list<Format> formats,
                    const std::string& what) {
  const std::string label = "accessor " + std::to_string(index) + " (" + what + ")";
  const tinygltf::Accessor& a = checked_accessor(ctx.model, index, type, formats, what, label);
  const Format format{a.componentType, a.normalized};
  const uint64_t components = uint64_t(type_components(type));
  const uint64_t elem = components * uint64_t(component_size(format.component));
  if (a.count > ctx.budget_left / (components * sizeof(T)))
    fail(label + ": count " + std::to_string(a.count) + " is over the memory budget");
  charge(ctx, a.count * components * sizeof(T), label);
  const Placement at = place(ctx.model, a, elem, label);
  std::vector<T> out(size_t(a.count * components), T(0));
  with_component_type(format.component, [&](auto stored) {
    using C = decltype(stored);
    auto store = [&](size_t element, const unsigned char* p) {
      for (uint64_t c = 0; c < components; ++c) {
        const double v = load_as<C>(p + c * sizeof(C), format.normalized);
        if constexpr (std::is_floating_point_v<C>)
          if (!std::isfinite(v)) fail(label + ": non-finite value at element " + std::to_string(element));
        out[size_t(element * components + c)] = T(v);
      }
    };
    if (at.base)
      for (size_t i = 0; i < a.count; ++i) store(i, at.base + a.byteOffset + i * at.stride);
    // No bufferView: the base is zeros (glTF), usually replaced by sparse values.
    if (a.sparse.isSparse) read_sparse(ctx.model, a, elem, label, store);
  });
  return out;
}

template std::vector<float> read<float>(ImportContext&, int, int, std::initializer_list<Format>, const std::string&);
template std::vector<uint32_t> read<uint32_t>(ImportContext&, int, int, std::initializer_list<Format>,
                                              const std::string&);

int attribute_accessor(const tinygltf::Primitive& src, const std::string& name) {
  auto it = src.attributes.find(name);
  return it == src.attributes.end() ? -1 : it->second;
}

std::vector<float> read_vertex(ImportContext& ctx, const tinygltf::Primitive& src, const std::string& name, int type,
                               std::initializer_list<Format> formats, const std::string& label, std::size_t n) {
  const int accessor = attribute_accessor(src, name);
  std::vector<float> values = read<float>(ctx, accessor, type, formats, label + " " + name);
  if (values.size() != n * size_t(type_components(type)))
    fail("accessor " + std::to_string(accessor) + " (" + label + " " + name + "): count " +
         std::to_string(values.size() / size_t(type_components(type))) + " differs from POSITION count " +
         std::to_string(n));
  return values;
}

}  // namespace pm::importer
