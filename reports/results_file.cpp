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

namespace lamiflow::reports {

namespace {

constexpr hsize_t k_compress_threshold_bytes = 64 * 1024;
constexpr hsize_t k_frame_chunk_target_bytes = 256 * 1024;
// History datasets stay uncompressed: an uncompressed chunk is rewritten in place, whereas a
// recompressed chunk of a different size is moved and leaves a hole in the file.
constexpr hsize_t k_history_chunk_elements = 1024;

const char* const k_frames_group = "frames";
const char* const k_history_group = "history";
const char* const k_mesh_group = "mesh";
const char* const k_failure_group = "failure";

// Owns one HDF5 identifier and closes it with the matching H5?close function.
class Handle {
 public:
  using Closer = herr_t (*)(hid_t);

  Handle() = default;
  Handle(hid_t id, Closer closer) : m_id(id), m_closer(closer) {}
  ~Handle() { reset(); }
  Handle(Handle&& other) noexcept
      : m_id(std::exchange(other.m_id, H5I_INVALID_HID)), m_closer(other.m_closer) {}
  Handle& operator=(Handle&& other) noexcept {
    if (this != &other) {
      reset();
      m_id = std::exchange(other.m_id, H5I_INVALID_HID);
      m_closer = other.m_closer;
    }
    return *this;
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;

  hid_t get() const { return m_id; }
  bool valid() const { return m_id >= 0; }
  /// Forgets the identifier without closing it (a broken file: see k_no_close_at_exit).
  void release() { m_id = H5I_INVALID_HID; }
  void reset() {
    if (m_id >= 0 && m_closer != nullptr) m_closer(m_id);
    m_id = H5I_INVALID_HID;
  }

 private:
  hid_t m_id = H5I_INVALID_HID;
  Closer m_closer = nullptr;
};

// Silences HDF5's automatic error printing for the lifetime of the object and restores the
// previous handler afterwards; the error stack is still filled and read by error_detail().
class ErrorSilencer {
 public:
  ErrorSilencer() {
    m_saved = H5Eget_auto2(H5E_DEFAULT, &m_function, &m_data) >= 0;
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  ~ErrorSilencer() {
    if (m_saved) H5Eset_auto2(H5E_DEFAULT, m_function, m_data);
  }
  ErrorSilencer(const ErrorSilencer&) = delete;
  ErrorSilencer& operator=(const ErrorSilencer&) = delete;

 private:
  H5E_auto2_t m_function = nullptr;
  void* m_data = nullptr;
  bool m_saved = false;
};

herr_t innermost_error(unsigned n, const H5E_error2_t* error, void* data) {
  if (n == 0 && error != nullptr && error->desc != nullptr) {
    std::string text = error->desc;
    std::replace(text.begin(), text.end(), '\n', ' ');  // one line in the message
    *static_cast<std::string*>(data) = text;
  }
  return 0;
}

// The most specific message on HDF5's error stack (empty if none); clears the stack.
std::string error_detail() {
  std::string detail;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, innermost_error, &detail);
  H5Eclear2(H5E_DEFAULT);
  return detail;
}

[[noreturn]] void throw_error(const std::string& path, const std::string& object,
                              const std::string& what) {
  std::string message = "results file '" + path + "': " + object + ": " + what;
  const std::string detail = error_detail();
  if (!detail.empty()) message += " (HDF5: " + detail + ")";
  throw IoError(message);
}

// HDF5 closes every open file at exit (H5_term_library, registered with atexit when the
// library starts). A file whose flush failed (a full disk) crashes it there (HDF5 1.10,
// H5F__close_cb): the writer keeps such a file open instead (ResultsWriter::broken), and the
// library is told before its first call not to close files at exit. Every handle is closed by
// its owner before that anyway.
const bool k_no_close_at_exit = [] { return H5dont_atexit() >= 0; }();

// The room check (ResultsWriter): bytes kept free for the status and the /failure record.
constexpr std::uint64_t k_room_reserve_bytes = 64 * 1024;

// The room check found too little space: nothing was written, the file is consistent.
class NoRoom : public IoError {
 public:
  using IoError::IoError;
};

// From its construction to its end, an exception (a failed HDF5 call) marks the file broken.
class BrokenOnThrow {
 public:
  explicit BrokenOnThrow(bool& broken) : m_broken(broken), m_exceptions(std::uncaught_exceptions()) {}
  ~BrokenOnThrow() {
    if (std::uncaught_exceptions() > m_exceptions) m_broken = true;
  }
  BrokenOnThrow(const BrokenOnThrow&) = delete;
  BrokenOnThrow& operator=(const BrokenOnThrow&) = delete;

 private:
  bool& m_broken;
  int m_exceptions;
};

// Context of one operation: the file path and the HDF5 object it concerns, for error messages.
struct Where {
  const std::string& path;
  std::string object;

  [[noreturn]] void fail(const std::string& what) const { throw_error(path, object, what); }
  Handle own(hid_t id, Handle::Closer closer, const char* what) const {
    if (id < 0) fail(what);
    return Handle(id, closer);
  }
  void check(herr_t status, const char* what) const {
    if (status < 0) fail(what);
  }
  Where child(const std::string& name) const {
    return Where{path, (object == "/" ? "/" : object + "/") + name};
  }
};

std::string frame_name(int k) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%06d", k);
  return buffer;
}

bool link_exists(hid_t location, const std::string& name, const Where& where) {
  const htri_t exists = H5Lexists(location, name.c_str(), H5P_DEFAULT);
  if (exists < 0) where.child(name).fail("cannot check whether the object exists");
  return exists > 0;
}

Handle open_group(hid_t location, const std::string& name, const Where& where) {
  return where.own(H5Gopen2(location, name.c_str(), H5P_DEFAULT), H5Gclose, "cannot open group");
}

Handle create_group(hid_t location, const std::string& name, const Where& where) {
  return where.own(H5Gcreate2(location, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                   H5Gclose, "cannot create group");
}

Handle utf8_string_type(const Where& where) {
  Handle type = where.own(H5Tcopy(H5T_C_S1), H5Tclose, "cannot create string type");
  where.check(H5Tset_size(type.get(), H5T_VARIABLE), "cannot create string type");
  where.check(H5Tset_cset(type.get(), H5T_CSET_UTF8), "cannot create string type");
  return type;
}

// Creates (or replaces) a scalar attribute.
void write_scalar_attribute(hid_t object, const std::string& name, hid_t file_type,
                            hid_t memory_type, const void* value, const Where& where) {
  const htri_t exists = H5Aexists(object, name.c_str());
  if (exists < 0) where.fail("cannot check whether attribute '" + name + "' exists");
  if (exists > 0) where.check(H5Adelete(object, name.c_str()), "cannot replace attribute");
  Handle space = where.own(H5Screate(H5S_SCALAR), H5Sclose, "cannot create dataspace");
  Handle attribute = where.own(
      H5Acreate2(object, name.c_str(), file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT),
      H5Aclose, ("cannot create attribute '" + name + "'").c_str());
  where.check(H5Awrite(attribute.get(), memory_type, value),
              ("cannot write attribute '" + name + "'").c_str());
}

void write_string_attribute(hid_t object, const std::string& name, const std::string& value,
                            const Where& where) {
  Handle type = utf8_string_type(where);
  const char* text = value.c_str();
  write_scalar_attribute(object, name, type.get(), type.get(), &text, where);
}

void read_scalar_attribute(hid_t object, const std::string& name, hid_t memory_type, void* value,
                           const Where& where) {
  const std::string what = "cannot read attribute '" + name + "'";
  Handle attribute =
      where.own(H5Aopen(object, name.c_str(), H5P_DEFAULT), H5Aclose, what.c_str());
  Handle space = where.own(H5Aget_space(attribute.get()), H5Sclose, what.c_str());
  if (H5Sget_simple_extent_npoints(space.get()) != 1) where.fail(what + ": not a scalar");
  where.check(H5Aread(attribute.get(), memory_type, value), what.c_str());
}

// Reads a scalar string attribute stored either as variable-length or fixed-length string.
std::string read_string_attribute(hid_t object, const std::string& name, const Where& where) {
  const std::string what = "cannot read attribute '" + name + "'";
  Handle attribute =
      where.own(H5Aopen(object, name.c_str(), H5P_DEFAULT), H5Aclose, what.c_str());
  Handle file_type = where.own(H5Aget_type(attribute.get()), H5Tclose, what.c_str());
  if (H5Tget_class(file_type.get()) != H5T_STRING) where.fail(what + ": not a string");
  Handle space = where.own(H5Aget_space(attribute.get()), H5Sclose, what.c_str());
  if (H5Sget_simple_extent_npoints(space.get()) != 1) where.fail(what + ": not a scalar");

  const htri_t variable = H5Tis_variable_str(file_type.get());
  if (variable < 0) where.fail(what);
  if (variable > 0) {
    Handle memory_type = where.own(H5Tcopy(H5T_C_S1), H5Tclose, what.c_str());
    where.check(H5Tset_size(memory_type.get(), H5T_VARIABLE), what.c_str());
    where.check(H5Tset_cset(memory_type.get(), H5Tget_cset(file_type.get())), what.c_str());
    char* text = nullptr;
    where.check(H5Aread(attribute.get(), memory_type.get(), &text), what.c_str());
    std::string value = text != nullptr ? text : "";
    H5free_memory(text);
    return value;
  }
  const std::size_t size = H5Tget_size(file_type.get());
  std::string buffer(size, '\0');
  where.check(H5Aread(attribute.get(), file_type.get(), buffer.data()), what.c_str());
  buffer.resize(std::strlen(buffer.c_str()));
  if (H5Tget_strpad(file_type.get()) == H5T_STR_SPACEPAD) {
    buffer.erase(buffer.find_last_not_of(' ') + 1);
  }
  return buffer;
}

// Writes a whole dataset in one go: chunked and deflated above the size threshold when the
// library offers deflate, contiguous otherwise.
void write_dataset(hid_t location, const std::string& name, hid_t file_type, hid_t memory_type,
                   const void* data, std::span<const hsize_t> dims, const Where& where,
                   bool compress_available, bool shuffle_available) {
  const Where target = where.child(name);
  const int rank = static_cast<int>(dims.size());
  hsize_t elements = 1;
  for (hsize_t d : dims) elements *= d;
  const hsize_t element_size = H5Tget_size(memory_type);
  const hsize_t bytes = elements * element_size;

  Handle space = target.own(H5Screate_simple(rank, dims.data(), nullptr), H5Sclose,
                            "cannot create dataspace");
  Handle properties = target.own(H5Pcreate(H5P_DATASET_CREATE), H5Pclose,
                                 "cannot create dataset properties");
  target.check(H5Pset_obj_track_times(properties.get(), false), "cannot set dataset properties");
  if (compress_available && bytes > k_compress_threshold_bytes) {
    std::array<hsize_t, H5S_MAX_RANK> chunk{};
    hsize_t row_bytes = element_size;
    for (int i = 1; i < rank; ++i) {
      chunk[i] = dims[i];
      row_bytes *= dims[i];
    }
    chunk[0] = std::clamp<hsize_t>(k_frame_chunk_target_bytes / row_bytes, 1, dims[0]);
    target.check(H5Pset_chunk(properties.get(), rank, chunk.data()), "cannot set chunking");
    if (shuffle_available) {
      target.check(H5Pset_shuffle(properties.get()), "cannot set shuffle filter");
    }
    target.check(H5Pset_deflate(properties.get(), 1), "cannot set deflate filter");
  }
  Handle dataset = target.own(H5Dcreate2(location, name.c_str(), file_type, space.get(),
                                         H5P_DEFAULT, properties.get(), H5P_DEFAULT),
                              H5Dclose, "cannot create dataset");
  if (elements > 0) {
    target.check(H5Dwrite(dataset.get(), memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data),
                 "cannot write dataset");
  }
}

// Reads a whole dataset converted to memory_type; returns its dimensions in dims.
template <class T>
std::vector<T> read_dataset(hid_t location, const std::string& name, hid_t memory_type,
                            std::vector<hsize_t>* dims, const Where& where) {
  const Where target = where.child(name);
  if (!link_exists(location, name, where)) target.fail("dataset does not exist");
  Handle dataset = target.own(H5Dopen2(location, name.c_str(), H5P_DEFAULT), H5Dclose,
                              "cannot open dataset");
  Handle space = target.own(H5Dget_space(dataset.get()), H5Sclose, "cannot read dataspace");
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0) target.fail("cannot read dataspace");
  std::vector<hsize_t> extent(static_cast<std::size_t>(rank));
  if (rank > 0 && H5Sget_simple_extent_dims(space.get(), extent.data(), nullptr) < 0) {
    target.fail("cannot read dataspace");
  }
  const hssize_t elements = H5Sget_simple_extent_npoints(space.get());
  if (elements < 0) target.fail("cannot read dataspace");
  std::vector<T> values(static_cast<std::size_t>(elements));
  if (elements > 0) {
    target.check(H5Dread(dataset.get(), memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT,
                         values.data()),
                 "cannot read dataset");
  }
  if (dims != nullptr) *dims = std::move(extent);
  return values;
}

void check_object_name(const std::string& name, const Where& where) {
  if (name.empty() || name == "." || name.find('/') != std::string::npos) {
    where.fail("invalid name '" + name + "' (must be non-empty and contain no '/')");
  }
}

struct FieldToWrite {
  std::string name;
  std::span<const double> data;
  int components;
  bool per_node;  // true: N rows, false: M rows; only checked against the mesh for built-ins
  bool check_rows;
};

}  // namespace

// ---------------------------------------------------------------------------------------------
// ResultsWriter

struct ResultsWriter::Impl {
  struct HistorySet {
    Handle dataset;
    std::vector<double> written;  // what the file holds, to rewrite only the changed tail
  };

  std::string m_path;
  Handle m_file;
  Handle m_frames;
  Handle m_history;
  std::map<std::string, HistorySet> m_history_sets;
  int m_frames_written = 0;
  bool m_mesh_written = false;
  std::size_t m_node_count = 0;
  std::size_t m_element_count = 0;
  bool m_deflate = false;
  bool m_shuffle = false;
  bool m_broken = false;       // an HDF5 write failed: nothing more is written (broken())
  bool m_room_check = true;    // LAMIFLOW_RESULTS_ROOM_CHECK=off turns it off (tests of the failure path)
  std::string m_dir;           // the folder of the file, for the free-space query

  Where where(std::string object) const { return Where{m_path, std::move(object)}; }

  // Refuses to write after an earlier HDF5 failure.
  void check_writable(const Where& where) const {
    if (m_broken) where.fail("not written: an earlier write to this file failed");
  }
  // Bytes that can still be added to the file: the free space of its disk and the process's
  // file size limit (RLIMIT_FSIZE, `ulimit -f`).
  std::uint64_t room() const {
    std::uint64_t r = UINT64_MAX;
    rlimit limit{};
    if (getrlimit(RLIMIT_FSIZE, &limit) == 0 && limit.rlim_cur != RLIM_INFINITY) {
      hsize_t size = 0;
      if (H5Fget_filesize(m_file.get(), &size) < 0) size = 0;
      r = limit.rlim_cur > size ? limit.rlim_cur - size : 0;
    }
    struct statvfs fs {};
    if (statvfs(m_dir.c_str(), &fs) == 0) r = std::min<std::uint64_t>(r, std::uint64_t(fs.f_bavail) * fs.f_frsize);
    return r;
  }

  // Throws NoRoom, before anything is written, when `bytes` (an upper estimate of what the
  // next write adds) and the reserve do not fit into room().
  void ensure_room(std::uint64_t bytes, const Where& where) const {
    if (!m_room_check) return;
    const std::uint64_t r = room();
    if (r >= bytes + k_room_reserve_bytes) return;
    std::string message = "results file '" + m_path + "': " + where.object + ": not written: it needs about " +
                          std::to_string((bytes + 1023) / 1024) + " KiB and " + std::to_string(r / 1024) +
                          " KiB remain, of which " + std::to_string(k_room_reserve_bytes / 1024) +
                          " KiB are kept for the status record (disk full or file size limit); the file keeps "
                          "what was written before";
    throw NoRoom(message);
  }

  void flush(const Where& where) const {
    where.check(H5Fflush(m_file.get(), H5F_SCOPE_GLOBAL), "cannot flush file");
  }

  void write_doubles(hid_t location, const std::string& name, std::span<const double> data,
                     int components, const Where& where) const {
    const std::array<hsize_t, 2> dims{data.size() / static_cast<std::size_t>(components),
                                      static_cast<hsize_t>(components)};
    write_dataset(location, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, data.data(),
                  std::span<const hsize_t>(dims.data(), components == 1 ? 1 : 2), where,
                  m_deflate, m_shuffle);
  }
};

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

struct ResultsReader::Impl {
  std::string m_path;
  Handle m_file;

  Where where(std::string object) const { return Where{m_path, std::move(object)}; }

  Handle open_frame(int k, const Where& where) const {
    const Where frames = this->where(std::string("/") + k_frames_group);
    if (k < 0 || !link_exists(m_file.get(), k_frames_group, this->where("/"))) {
      where.fail("frame does not exist");
    }
    Handle group = open_group(m_file.get(), k_frames_group, frames);
    const std::string name = frame_name(k);
    if (!link_exists(group.get(), name, frames)) where.fail("frame does not exist");
    return open_group(group.get(), name, where);
  }

  Where frame_where(int k) const {
    return where(std::string("/") + k_frames_group + "/" + (k < 0 ? std::to_string(k)
                                                                     : frame_name(k)));
  }

  // Names of the links in a group, in name order.
  std::vector<std::string> link_names(hid_t group, const Where& where) const {
    H5G_info_t info;
    where.check(H5Gget_info(group, &info), "cannot read group");
    std::vector<std::string> names;
    names.reserve(info.nlinks);
    for (hsize_t i = 0; i < info.nlinks; ++i) {
      const ssize_t length = H5Lget_name_by_idx(group, ".", H5_INDEX_NAME, H5_ITER_INC, i,
                                                nullptr, 0, H5P_DEFAULT);
      if (length < 0) where.fail("cannot list group");
      std::string name(static_cast<std::size_t>(length) + 1, '\0');
      if (H5Lget_name_by_idx(group, ".", H5_INDEX_NAME, H5_ITER_INC, i, name.data(),
                             name.size(), H5P_DEFAULT) < 0) {
        where.fail("cannot list group");
      }
      name.resize(static_cast<std::size_t>(length));
      names.push_back(std::move(name));
    }
    return names;
  }

  // Names of the members of a group that are of the given identifier type.
  std::vector<std::string> members(const char* group_name, H5I_type_t type) const {
    const Where where = this->where(std::string("/") + group_name);
    if (!link_exists(m_file.get(), group_name, this->where("/"))) return {};
    Handle group = open_group(m_file.get(), group_name, where);
    std::vector<std::string> result;
    for (std::string& name : link_names(group.get(), where)) {
      Handle object = where.child(name).own(H5Oopen(group.get(), name.c_str(), H5P_DEFAULT),
                                            H5Oclose, "cannot open object");
      if (H5Iget_type(object.get()) == type) result.push_back(std::move(name));
    }
    return result;
  }
};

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
