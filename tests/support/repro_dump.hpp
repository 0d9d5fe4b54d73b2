#pragma once
/// \file repro_dump.hpp
/// Test support of the reproducibility tests (tests/unit/test_reproducible.cpp and the probe
/// tests/tools/repro_probe.cpp they run in separate processes): named arrays written and read
/// as raw bytes, so that two processes' results can be compared bit for bit.
#include <cstdint>
#include <cstring>
#include <fstream>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/model.hpp"

namespace lamiflow::test {

/// name -> raw bytes of the array, in the order written.
using Dump = std::map<std::string, std::string>;

template <class T>
void put(Dump& d, const std::string& name, const std::vector<T>& v) {
  d[name].assign(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
}

template <class T>
std::vector<T> get(const Dump& d, const std::string& name) {
  const std::string& s = d.at(name);
  std::vector<T> v(s.size() / sizeof(T));
  std::memcpy(v.data(), s.data(), v.size() * sizeof(T));
  return v;
}

/// The triangulations of the model's mesh tools (the molds): vertices and triangles as built.
inline Dump mold_dump(const ModelSpec& m) {
  Dump d;
  for (const auto& t : m.tools) {
    if (t.shape != ToolShape::mesh) continue;
    put(d, t.name + ".vertices", t.surface.vertices);
    put(d, t.name + ".triangles", t.surface.triangles);
  }
  return d;
}

inline void write_dump(const Dump& d, const std::string& path) {
  std::ofstream f(path, std::ios::binary);
  for (const auto& [name, bytes] : d) {
    const std::uint64_t n = name.size(), b = bytes.size();
    f.write(reinterpret_cast<const char*>(&n), sizeof n).write(name.data(), static_cast<std::streamsize>(n));
    f.write(reinterpret_cast<const char*>(&b), sizeof b).write(bytes.data(), static_cast<std::streamsize>(b));
  }
  if (!f) throw std::runtime_error("cannot write " + path);
}

inline Dump read_dump(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error("cannot read " + path);
  Dump d;
  std::uint64_t n = 0, b = 0;
  while (f.read(reinterpret_cast<char*>(&n), sizeof n)) {
    std::string name(n, '\0'), bytes;
    f.read(name.data(), static_cast<std::streamsize>(n)).read(reinterpret_cast<char*>(&b), sizeof b);
    bytes.resize(b);
    f.read(bytes.data(), static_cast<std::streamsize>(b));
    if (!f) throw std::runtime_error("truncated " + path);
    d.emplace(std::move(name), std::move(bytes));
  }
  return d;
}

}  // namespace lamiflow::test
