#include "reports/results_file.hpp"

#include <hdf5.h>
#include <sys/resource.h>
#include <sys/statvfs.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <stdexcept>
#include <utility>

#include "reports/results_file_detail.hpp"

namespace lamiflow::reports {

// ---------------------------------------------------------------------------------------------
// ResultsWriter

ResultsWriter::ResultsWriter(const std::string& path) : m_impl(std::make_unique<Impl>()) {
  ErrorSilencer silencer;
  m_impl->m_path = path;
  const Where root = m_impl->where("/");
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  m_impl->m_dir = parent.empty() ? "." : parent.string();
  if (const char* e = std::getenv("LAMIFLOW_RESULTS_ROOM_CHECK"); e != nullptr && std::string(e) == "off")
    m_impl->m_room_check = false;
  // No compression: gzip + shuffle saved only ~25 % of a frame's size and made a 200,000-element
  // frame take 0.5-0.8 s instead of 0.04 s on this machine.
  m_impl->m_deflate = false;
  m_impl->m_shuffle = false;
  m_impl->m_file = root.own(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT),
                            H5Fclose, "cannot create file");
  m_impl->m_frames = create_group(m_impl->m_file.get(), k_frames_group, root.child(k_frames_group));
  m_impl->flush(root);
}

ResultsWriter::~ResultsWriter() {
  ErrorSilencer silencer;
  if (m_impl->m_broken) {
    // Closing would flush again and fail again (and HDF5 1.10 crashes later on such a file):
    // the identifiers are left open; the process's exit closes the descriptor.
    for (auto& [name, set] : m_impl->m_history_sets) set.dataset.release();
    m_impl->m_history.release();
    m_impl->m_frames.release();
    m_impl->m_file.release();
    return;
  }
  m_impl->m_history_sets.clear();
  m_impl->m_history.reset();
  m_impl->m_frames.reset();
  m_impl->m_file.reset();
}

void ResultsWriter::write_mesh(const MeshView& mesh) {
  ErrorSilencer silencer;
  Impl& impl = *m_impl;
  const Where where = impl.where(std::string("/") + k_mesh_group);
  if (impl.m_mesh_written) where.fail("mesh already written");
  if (mesh.nodes.size() % 3 != 0) where.fail("nodes size is not a multiple of 3");
  if (mesh.hexahedra.size() % 8 != 0) where.fail("hexahedra size is not a multiple of 8");
  const std::size_t node_count = mesh.nodes.size() / 3;
  const std::size_t element_count = mesh.hexahedra.size() / 8;
  if (!mesh.material.empty() && mesh.material.size() != element_count) {
    where.fail("material has " + std::to_string(mesh.material.size()) + " entries for " +
               std::to_string(element_count) + " elements");
  }
  if (!mesh.layer.empty() && mesh.layer.size() != element_count) {
    where.fail("layer has " + std::to_string(mesh.layer.size()) + " entries for " +
               std::to_string(element_count) + " elements");
  }
  std::string names;
  for (std::size_t i = 0; i < mesh.material_names.size(); ++i) {
    if (mesh.material_names[i].find(',') != std::string::npos) {
      where.fail("material name '" + mesh.material_names[i] + "' contains ','");
    }
    if (i > 0) names += ',';
    names += mesh.material_names[i];
  }

  impl.check_writable(where);
  impl.ensure_room(8 * mesh.nodes.size() + 8 * mesh.hexahedra.size() + 4 * (mesh.material.size() + mesh.layer.size()) +
                       names.size() + 16384,
                   where);
  BrokenOnThrow broken_on_throw(impl.m_broken);
  Handle group = create_group(impl.m_file.get(), k_mesh_group, where);
  const std::array<hsize_t, 2> node_dims{node_count, 3};
  write_dataset(group.get(), "nodes", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, mesh.nodes.data(),
                node_dims, where, impl.m_deflate, impl.m_shuffle);
  const std::array<hsize_t, 2> hex_dims{element_count, 8};
  write_dataset(group.get(), "hexahedra", H5T_STD_I64LE, H5T_NATIVE_INT64, mesh.hexahedra.data(),
                hex_dims, where, impl.m_deflate, impl.m_shuffle);
  const std::array<hsize_t, 1> element_dims{element_count};
  if (!mesh.material.empty()) {
    write_dataset(group.get(), "material", H5T_STD_I32LE, H5T_NATIVE_INT32, mesh.material.data(),
                  element_dims, where, impl.m_deflate, impl.m_shuffle);
  }
  if (!mesh.layer.empty()) {
    write_dataset(group.get(), "layer", H5T_STD_I32LE, H5T_NATIVE_INT32, mesh.layer.data(),
                  element_dims, where, impl.m_deflate, impl.m_shuffle);
  }
  write_string_attribute(group.get(), "material_names", names, where);
  impl.m_mesh_written = true;
  impl.m_node_count = node_count;
  impl.m_element_count = element_count;
  impl.flush(where);
}

void ResultsWriter::write_frame(const FrameView& frame) {
  ErrorSilencer silencer;
  Impl& impl = *m_impl;
  const std::string name = frame_name(impl.m_frames_written);
  const Where where = impl.where(std::string("/") + k_frames_group + "/" + name);

  std::vector<FieldToWrite> fields{
      {"positions", frame.positions, 3, true, true},
      {"velocities", frame.velocities, 3, true, true},
      {"orientation", frame.orientation, 6, false, true},
      {"stress", frame.stress, 6, false, true},
      {"pressure", frame.pressure, 1, false, true},
      {"jacobian", frame.jacobian, 1, false, true},
      {"viscosity", frame.viscosity, 1, false, true},
  };
  const std::size_t builtin_count = fields.size();
  for (const auto& [extra_name, extra] : frame.extra) {
    const Where target = where.child(extra_name);
    check_object_name(extra_name, target);
    for (std::size_t i = 0; i < builtin_count; ++i) {
      if (fields[i].name == extra_name) target.fail("extra field shadows a built-in field");
    }
    if (extra.second < 1) target.fail("components must be at least 1");
    fields.push_back({extra_name, extra.first, extra.second, false, false});
  }
  for (const FieldToWrite& field : fields) {
    if (field.data.empty()) continue;
    const Where target = where.child(field.name);
    const auto components = static_cast<std::size_t>(field.components);
    if (field.data.size() % components != 0) {
      target.fail("size " + std::to_string(field.data.size()) + " is not a multiple of " +
                  std::to_string(components) + " components");
    }
    if (field.check_rows && impl.m_mesh_written) {
      const std::size_t expected = field.per_node ? impl.m_node_count : impl.m_element_count;
      if (field.data.size() / components != expected) {
        target.fail(std::to_string(field.data.size() / components) + " rows, the mesh has " +
                    std::to_string(expected) + (field.per_node ? " nodes" : " elements"));
      }
    }
  }

  impl.check_writable(where);
  std::uint64_t bytes = 8192;
  for (const FieldToWrite& field : fields) bytes += 8 * field.data.size() + 2048;
  impl.ensure_room(bytes, where);
  BrokenOnThrow broken_on_throw(impl.m_broken);
  Handle group = create_group(impl.m_frames.get(), name, where);
  try {
    write_scalar_attribute(group.get(), "time", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &frame.time,
                           where);
    for (const FieldToWrite& field : fields) {
      if (!field.data.empty()) {
        impl.write_doubles(group.get(), field.name, field.data, field.components, where);
      }
    }
  } catch (...) {
    group.reset();
    H5Ldelete(impl.m_frames.get(), name.c_str(), H5P_DEFAULT);
    H5Eclear2(H5E_DEFAULT);
    throw;
  }
  group.reset();
  ++impl.m_frames_written;
  fault_point("frame");
  impl.flush(where);
}

void ResultsWriter::write_history(const std::map<std::string, std::vector<double>>& history) {
  ErrorSilencer silencer;
  Impl& impl = *m_impl;
  const Where where = impl.where(std::string("/") + k_history_group);
  for (const auto& entry : history) check_object_name(entry.first, where.child(entry.first));
  impl.check_writable(where);
  {
    // New chunks of the growing datasets (k_history_chunk_elements each) and new datasets.
    std::uint64_t bytes = 8192;
    const auto chunks = [](std::size_t n) { return (n + k_history_chunk_elements - 1) / k_history_chunk_elements; };
    for (const auto& [name, values] : history) {
      const auto it = impl.m_history_sets.find(name);
      const std::size_t old = it == impl.m_history_sets.end() ? 0 : it->second.written.size();
      if (it == impl.m_history_sets.end()) bytes += 1536;
      if (chunks(values.size()) > chunks(old)) bytes += (chunks(values.size()) - chunks(old)) * (8 * k_history_chunk_elements + 512);
    }
    impl.ensure_room(bytes, where);
  }
  BrokenOnThrow broken_on_throw(impl.m_broken);
  if (!impl.m_history.valid()) {
    impl.m_history = create_group(impl.m_file.get(), k_history_group, where);
  }

  for (auto it = impl.m_history_sets.begin(); it != impl.m_history_sets.end();) {
    if (history.count(it->first) != 0) {
      ++it;
      continue;
    }
    it->second.dataset.reset();
    where.child(it->first).check(H5Ldelete(impl.m_history.get(), it->first.c_str(), H5P_DEFAULT),
                                 "cannot delete stale history dataset");
    it = impl.m_history_sets.erase(it);
  }

  for (const auto& [name, values] : history) {
    const Where target = where.child(name);
    auto [it, inserted] = impl.m_history_sets.try_emplace(name);
    Impl::HistorySet& set = it->second;
    if (inserted) {
      try {
        const hsize_t initial = 0;
        const hsize_t maximum = H5S_UNLIMITED;
        const hsize_t chunk = k_history_chunk_elements;
        Handle space = target.own(H5Screate_simple(1, &initial, &maximum), H5Sclose,
                                  "cannot create dataspace");
        Handle properties = target.own(H5Pcreate(H5P_DATASET_CREATE), H5Pclose,
                                       "cannot create dataset properties");
        target.check(H5Pset_chunk(properties.get(), 1, &chunk), "cannot set chunking");
        target.check(H5Pset_obj_track_times(properties.get(), false),
                     "cannot set dataset properties");
        set.dataset = target.own(H5Dcreate2(impl.m_history.get(), name.c_str(), H5T_IEEE_F64LE,
                                            space.get(), H5P_DEFAULT, properties.get(),
                                            H5P_DEFAULT),
                                 H5Dclose, "cannot create dataset");
      } catch (...) {
        impl.m_history_sets.erase(it);
        throw;
      }
    }

    const auto same_bits = [](double a, double b) {
      return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
    };
    const std::size_t common = std::min(values.size(), set.written.size());
    const std::size_t first = static_cast<std::size_t>(
        std::mismatch(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(common),
                      set.written.begin(), same_bits)
            .first -
        values.begin());
    if (first == values.size() && values.size() == set.written.size()) continue;

    std::vector<double> previous = std::move(set.written);
    set.written.clear();
    const hsize_t size = values.size();
    if (size != previous.size()) {
      target.check(H5Dset_extent(set.dataset.get(), &size), "cannot resize dataset");
    }
    if (first < values.size()) {
      const hsize_t start = first;
      const hsize_t count = values.size() - first;
      Handle file_space = target.own(H5Dget_space(set.dataset.get()), H5Sclose,
                                     "cannot read dataspace");
      target.check(H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, &start, nullptr, &count,
                                       nullptr),
                   "cannot select range");
      Handle memory_space = target.own(H5Screate_simple(1, &count, nullptr), H5Sclose,
                                       "cannot create dataspace");
      target.check(H5Dwrite(set.dataset.get(), H5T_NATIVE_DOUBLE, memory_space.get(),
                            file_space.get(), H5P_DEFAULT, values.data() + first),
                   "cannot write dataset");
    }
    set.written = values;
  }
  fault_point("history_write");
  impl.flush(where);
}

void ResultsWriter::write_attribute(const std::string& name, const std::string& value) {
  ErrorSilencer silencer;
  const Where where = m_impl->where("/");
  if (name.empty()) where.fail("attribute name is empty");
  m_impl->check_writable(where);
  m_impl->ensure_room(2 * value.size() + 8192, where);
  BrokenOnThrow broken_on_throw(m_impl->m_broken);
  write_string_attribute(m_impl->m_file.get(), name, value, where);
  m_impl->flush(where);
}

void ResultsWriter::write_failure(const FailureInfo& failure) {
  ErrorSilencer silencer;
  Impl& impl = *m_impl;
  const Where where = impl.where(std::string("/") + k_failure_group);
  impl.check_writable(where);  // no room check: it uses the reserve
  BrokenOnThrow broken_on_throw(impl.m_broken);
  if (link_exists(impl.m_file.get(), k_failure_group, impl.where("/"))) {
    where.check(H5Ldelete(impl.m_file.get(), k_failure_group, H5P_DEFAULT),
                "cannot replace the previous failure record");
  }
  Handle group = create_group(impl.m_file.get(), k_failure_group, where);
  write_string_attribute(group.get(), "message", failure.message, where);
  write_scalar_attribute(group.get(), "step", H5T_STD_I64LE, H5T_NATIVE_INT64, &failure.step,
                         where);
  write_scalar_attribute(group.get(), "element", H5T_STD_I64LE, H5T_NATIVE_INT64,
                         &failure.element, where);
  write_scalar_attribute(group.get(), "time", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &failure.time,
                         where);
  write_string_attribute(group.get(), "kind", failure.kind, where);
  const std::array<hsize_t, 1> dims{3};
  write_dataset(group.get(), "position", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, failure.position, dims,
                where, impl.m_deflate, impl.m_shuffle);
  group.reset();
  impl.flush(where);
}

void ResultsWriter::write_tool(const std::string& name, std::span<const double> vertices,
                               std::span<const std::int64_t> triangles, bool moving) {
  ErrorSilencer silencer;
  Impl& impl = *m_impl;
  const Where where = impl.where("/tools/" + name);
  check_object_name(name, where);
  if (vertices.size() % 3 != 0 || triangles.size() % 3 != 0) where.fail("vertices and triangles need 3 entries per row");
  impl.check_writable(where);
  impl.ensure_room(8 * (vertices.size() + triangles.size()) + 16384, where);
  BrokenOnThrow broken_on_throw(impl.m_broken);
  if (!link_exists(impl.m_file.get(), "tools", impl.where("/"))) {
    Handle g = create_group(impl.m_file.get(), "tools", impl.where("/tools"));
    write_string_attribute(g.get(), "order", "", impl.where("/tools"));
  }
  Handle tools = open_group(impl.m_file.get(), "tools", impl.where("/tools"));
  std::string order = read_string_attribute(tools.get(), "order", impl.where("/tools"));
  order += (order.empty() ? "" : ",") + name;
  write_string_attribute(tools.get(), "order", order, impl.where("/tools"));
  Handle group = create_group(tools.get(), name, where);
  const std::array<hsize_t, 2> vd{vertices.size() / 3, 3};
  write_dataset(group.get(), "vertices", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, vertices.data(), vd, where, impl.m_deflate,
                impl.m_shuffle);
  const std::array<hsize_t, 2> td{triangles.size() / 3, 3};
  write_dataset(group.get(), "triangles", H5T_STD_I64LE, H5T_NATIVE_INT64, triangles.data(), td, where, impl.m_deflate,
                impl.m_shuffle);
  write_string_attribute(group.get(), "moving", moving ? "true" : "false", where);
  group.reset();
  impl.flush(where);
}

int ResultsWriter::frames_written() const { return m_impl->m_frames_written; }

bool ResultsWriter::broken() const { return m_impl->m_broken; }

void ResultsWriter::write_status(const std::string& status, const std::string& message) {
  ErrorSilencer silencer;
  Impl& impl = *m_impl;
  const Where where = impl.where("/");
  impl.check_writable(where);
  BrokenOnThrow broken_on_throw(impl.m_broken);
  // A fixed-size string written in place: no new space in the file once it exists.
  constexpr std::size_t size = 16;
  if (status.size() >= size) where.fail("status '" + status + "' is too long");
  char text[size] = {};
  std::memcpy(text, status.data(), status.size());
  Handle type = where.own(H5Tcopy(H5T_C_S1), H5Tclose, "cannot create string type");
  where.check(H5Tset_size(type.get(), size), "cannot create string type");
  where.check(H5Tset_strpad(type.get(), H5T_STR_NULLTERM), "cannot create string type");
  const htri_t exists = H5Aexists(impl.m_file.get(), "status");
  if (exists < 0) where.fail("cannot check whether attribute 'status' exists");
  Handle attribute;
  if (exists > 0) {
    attribute = where.own(H5Aopen(impl.m_file.get(), "status", H5P_DEFAULT), H5Aclose, "cannot open attribute 'status'");
  } else {
    Handle space = where.own(H5Screate(H5S_SCALAR), H5Sclose, "cannot create dataspace");
    attribute = where.own(H5Acreate2(impl.m_file.get(), "status", type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT),
                          H5Aclose, "cannot create attribute 'status'");
  }
  where.check(H5Awrite(attribute.get(), type.get(), text), "cannot write attribute 'status'");
  attribute.reset();
  impl.flush(where);
  if (!message.empty()) {
    write_string_attribute(impl.m_file.get(), "status_message", message, where);
    impl.flush(where);
  }
}

// ---------------------------------------------------------------------------------------------
// ResultsReader
ResultsReader::ResultsReader(const std::string& path) : m_impl(std::make_unique<Impl>()) {
  ErrorSilencer silencer;
  m_impl->m_path = path;
  const Where root = m_impl->where("/");
  std::error_code error;
  if (!std::filesystem::exists(path, error)) root.fail("cannot open: file does not exist");
  m_impl->m_file = root.own(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose,
                            "cannot open file (not an HDF5 file, or locked by a writer?)");
}

ResultsReader::~ResultsReader() {
  ErrorSilencer silencer;
  m_impl->m_file.reset();
}

int ResultsReader::frame_count() const {
  ErrorSilencer silencer;
  return static_cast<int>(m_impl->members(k_frames_group, H5I_GROUP).size());
}

double ResultsReader::frame_time(int k) const {
  ErrorSilencer silencer;
  const Where where = m_impl->frame_where(k);
  Handle frame = m_impl->open_frame(k, where);
  double time = 0.0;
  read_scalar_attribute(frame.get(), "time", H5T_NATIVE_DOUBLE, &time, where);
  return time;
}

bool ResultsReader::has_frame_field(int k, const std::string& name) const {
  ErrorSilencer silencer;
  const Where where = m_impl->frame_where(k);
  Handle frame = m_impl->open_frame(k, where);
  return link_exists(frame.get(), name, where);
}

std::vector<double> ResultsReader::frame_field(int k, const std::string& name, std::size_t* rows,
                                               std::size_t* cols) const {
  ErrorSilencer silencer;
  const Where where = m_impl->frame_where(k);
  Handle frame = m_impl->open_frame(k, where);
  std::vector<hsize_t> dims;
  std::vector<double> values =
      read_dataset<double>(frame.get(), name, H5T_NATIVE_DOUBLE, &dims, where);
  std::size_t row_count = dims.empty() ? 1 : static_cast<std::size_t>(dims[0]);
  std::size_t col_count = 1;
  for (std::size_t i = 1; i < dims.size(); ++i) col_count *= static_cast<std::size_t>(dims[i]);
  if (rows != nullptr) *rows = row_count;
  if (cols != nullptr) *cols = col_count;
  return values;
}

std::vector<std::string> ResultsReader::history_names() const {
  ErrorSilencer silencer;
  std::vector<std::string> names = m_impl->members(k_history_group, H5I_DATASET);
  std::sort(names.begin(), names.end());
  return names;
}

std::vector<double> ResultsReader::history(const std::string& name) const {
  ErrorSilencer silencer;
  const Where where = m_impl->where(std::string("/") + k_history_group);
  if (!link_exists(m_impl->m_file.get(), k_history_group, m_impl->where("/"))) {
    where.child(name).fail("dataset does not exist");
  }
  Handle group = open_group(m_impl->m_file.get(), k_history_group, where);
  return read_dataset<double>(group.get(), name, H5T_NATIVE_DOUBLE, nullptr, where);
}

std::vector<double> ResultsReader::mesh_nodes() const {
  ErrorSilencer silencer;
  const Where where = m_impl->where(std::string("/") + k_mesh_group);
  Handle group = open_group(m_impl->m_file.get(), k_mesh_group, where);
  return read_dataset<double>(group.get(), "nodes", H5T_NATIVE_DOUBLE, nullptr, where);
}

std::vector<std::int64_t> ResultsReader::mesh_hexahedra() const {
  ErrorSilencer silencer;
  const Where where = m_impl->where(std::string("/") + k_mesh_group);
  Handle group = open_group(m_impl->m_file.get(), k_mesh_group, where);
  return read_dataset<std::int64_t>(group.get(), "hexahedra", H5T_NATIVE_INT64, nullptr, where);
}

std::vector<std::int32_t> ResultsReader::mesh_int(const std::string& name) const {
  ErrorSilencer silencer;
  const Where where = m_impl->where(std::string("/") + k_mesh_group);
  Handle group = open_group(m_impl->m_file.get(), k_mesh_group, where);
  return read_dataset<std::int32_t>(group.get(), name, H5T_NATIVE_INT32, nullptr, where);
}

std::vector<std::string> ResultsReader::material_names() const {
  ErrorSilencer silencer;
  const Where where = m_impl->where(std::string("/") + k_mesh_group);
  Handle group = open_group(m_impl->m_file.get(), k_mesh_group, where);
  if (H5Aexists(group.get(), "material_names") <= 0) return {};
  const std::string all = read_string_attribute(group.get(), "material_names", where);
  std::vector<std::string> names;
  std::size_t start = 0;
  while (!all.empty() && start <= all.size()) {
    const std::size_t comma = std::min(all.find(',', start), all.size());
    names.push_back(all.substr(start, comma - start));
    start = comma + 1;
  }
  return names;
}

bool ResultsReader::has_failure() const {
  ErrorSilencer silencer;
  return link_exists(m_impl->m_file.get(), k_failure_group, m_impl->where("/"));
}

FailureInfo ResultsReader::failure() const {
  ErrorSilencer silencer;
  const Where where = m_impl->where(std::string("/") + k_failure_group);
  if (!link_exists(m_impl->m_file.get(), k_failure_group, m_impl->where("/"))) {
    where.fail("no failure record in this file");
  }
  Handle group = open_group(m_impl->m_file.get(), k_failure_group, where);
  FailureInfo info;
  info.message = read_string_attribute(group.get(), "message", where);
  read_scalar_attribute(group.get(), "step", H5T_NATIVE_INT64, &info.step, where);
  read_scalar_attribute(group.get(), "element", H5T_NATIVE_INT64, &info.element, where);
  read_scalar_attribute(group.get(), "time", H5T_NATIVE_DOUBLE, &info.time, where);
  const std::vector<double> position =
      read_dataset<double>(group.get(), "position", H5T_NATIVE_DOUBLE, nullptr, where);
  if (position.size() != 3) where.child("position").fail("expected 3 values");
  std::copy(position.begin(), position.end(), info.position);
  const htri_t has_kind = H5Aexists(group.get(), "kind");
  if (has_kind < 0) where.fail("cannot check whether attribute 'kind' exists");
  if (has_kind > 0) info.kind = read_string_attribute(group.get(), "kind", where);
  return info;
}

std::string ResultsReader::status() const {
  const std::string s = attribute("status");
  if (!s.empty()) return s;
  // Files from before the status: their end was recorded as the attribute `steps`.
  if (attribute("steps").empty()) return k_status_running;
  return has_failure() ? k_status_failed : k_status_completed;
}

std::string ResultsReader::attribute(const std::string& name) const {
  ErrorSilencer silencer;
  const Where where = m_impl->where("/");
  const htri_t exists = H5Aexists(m_impl->m_file.get(), name.c_str());
  if (exists < 0) where.fail("cannot check whether attribute '" + name + "' exists");
  if (exists == 0) return "";
  return read_string_attribute(m_impl->m_file.get(), name, where);
}

std::vector<std::string> ResultsReader::tool_names() const {
  ErrorSilencer silencer;
  const Impl& impl = *m_impl;
  std::vector<std::string> out;
  if (!link_exists(impl.m_file.get(), "tools", impl.where("/"))) return out;
  Handle tools = open_group(impl.m_file.get(), "tools", impl.where("/tools"));
  const std::string order = read_string_attribute(tools.get(), "order", impl.where("/tools"));
  std::string cur;
  for (char c : order) {
    if (c == ',') {
      out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  if (!cur.empty()) out.push_back(cur);
  return out;
}

std::vector<double> ResultsReader::tool_vertices(const std::string& name) const {
  ErrorSilencer silencer;
  const Impl& impl = *m_impl;
  const Where where = impl.where("/tools/" + name);
  Handle tools = open_group(impl.m_file.get(), "tools", impl.where("/tools"));
  Handle g = open_group(tools.get(), name, where);
  return read_dataset<double>(g.get(), "vertices", H5T_NATIVE_DOUBLE, nullptr, where);
}

std::vector<std::int64_t> ResultsReader::tool_triangles(const std::string& name) const {
  ErrorSilencer silencer;
  const Impl& impl = *m_impl;
  const Where where = impl.where("/tools/" + name);
  Handle tools = open_group(impl.m_file.get(), "tools", impl.where("/tools"));
  Handle g = open_group(tools.get(), name, where);
  return read_dataset<std::int64_t>(g.get(), "triangles", H5T_NATIVE_INT64, nullptr, where);
}

bool ResultsReader::tool_moving(const std::string& name) const {
  ErrorSilencer silencer;
  const Impl& impl = *m_impl;
  const Where where = impl.where("/tools/" + name);
  Handle tools = open_group(impl.m_file.get(), "tools", impl.where("/tools"));
  Handle g = open_group(tools.get(), name, where);
  return read_string_attribute(g.get(), "moving", where) == "true";
}

}  // namespace lamiflow::reports
