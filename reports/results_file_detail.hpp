#pragma once
/// \file results_file_detail.hpp
/// Private to reports/results_*.cpp: the HDF5 helpers of results.h5 (checked calls, handles,
/// datasets and attributes) and the state of ResultsWriter and ResultsReader, shared by
/// results_file.cpp (frames, history, status) and results_restart.cpp (the restart state).
#include <hdf5.h>
#include <sys/resource.h>
#include <sys/statvfs.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <map>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "reports/results_file.hpp"

namespace lamiflow::reports {

namespace detail {


constexpr hsize_t k_compress_threshold_bytes = 64 * 1024;
constexpr hsize_t k_frame_chunk_target_bytes = 256 * 1024;
// History datasets stay uncompressed: an uncompressed chunk is rewritten in place, whereas a
// recompressed chunk of a different size is moved and leaves a hole in the file.
constexpr hsize_t k_history_chunk_elements = 1024;

const char* const k_frames_group = "frames";
const char* const k_history_group = "history";
const char* const k_mesh_group = "mesh";
const char* const k_failure_group = "failure";
const char* const k_restart_group = "restart";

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

inline herr_t innermost_error(unsigned n, const H5E_error2_t* error, void* data) {
  if (n == 0 && error != nullptr && error->desc != nullptr) {
    std::string text = error->desc;
    std::replace(text.begin(), text.end(), '\n', ' ');  // one line in the message
    *static_cast<std::string*>(data) = text;
  }
  return 0;
}

// The most specific message on HDF5's error stack (empty if none); clears the stack.
inline std::string error_detail() {
  std::string detail;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, innermost_error, &detail);
  H5Eclear2(H5E_DEFAULT);
  return detail;
}

[[noreturn]] inline void throw_error(const std::string& path, const std::string& object,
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
inline const bool k_no_close_at_exit = [] { return H5dont_atexit() >= 0; }();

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

inline std::string frame_name(int k) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%06d", k);
  return buffer;
}

inline bool link_exists(hid_t location, const std::string& name, const Where& where) {
  const htri_t exists = H5Lexists(location, name.c_str(), H5P_DEFAULT);
  if (exists < 0) where.child(name).fail("cannot check whether the object exists");
  return exists > 0;
}

inline Handle open_group(hid_t location, const std::string& name, const Where& where) {
  return where.own(H5Gopen2(location, name.c_str(), H5P_DEFAULT), H5Gclose, "cannot open group");
}

inline Handle create_group(hid_t location, const std::string& name, const Where& where) {
  return where.own(H5Gcreate2(location, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                   H5Gclose, "cannot create group");
}

inline Handle utf8_string_type(const Where& where) {
  Handle type = where.own(H5Tcopy(H5T_C_S1), H5Tclose, "cannot create string type");
  where.check(H5Tset_size(type.get(), H5T_VARIABLE), "cannot create string type");
  where.check(H5Tset_cset(type.get(), H5T_CSET_UTF8), "cannot create string type");
  return type;
}

// Creates (or replaces) a scalar attribute.
inline void write_scalar_attribute(hid_t object, const std::string& name, hid_t file_type,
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

inline void write_string_attribute(hid_t object, const std::string& name, const std::string& value,
                            const Where& where) {
  Handle type = utf8_string_type(where);
  const char* text = value.c_str();
  write_scalar_attribute(object, name, type.get(), type.get(), &text, where);
}

inline void read_scalar_attribute(hid_t object, const std::string& name, hid_t memory_type, void* value,
                           const Where& where) {
  const std::string what = "cannot read attribute '" + name + "'";
  Handle attribute =
      where.own(H5Aopen(object, name.c_str(), H5P_DEFAULT), H5Aclose, what.c_str());
  Handle space = where.own(H5Aget_space(attribute.get()), H5Sclose, what.c_str());
  if (H5Sget_simple_extent_npoints(space.get()) != 1) where.fail(what + ": not a scalar");
  where.check(H5Aread(attribute.get(), memory_type, value), what.c_str());
}

// Reads a scalar string attribute stored either as variable-length or fixed-length string.
inline std::string read_string_attribute(hid_t object, const std::string& name, const Where& where) {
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
inline void write_dataset(hid_t location, const std::string& name, hid_t file_type, hid_t memory_type,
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
inline std::vector<T> read_dataset(hid_t location, const std::string& name, hid_t memory_type,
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

inline void check_object_name(const std::string& name, const Where& where) {
  if (name.empty() || name == "." || name.find('/') != std::string::npos) {
    where.fail("invalid name '" + name + "' (must be non-empty and contain no '/')");
  }
}

// Names of the links in a group, in name order.
inline std::vector<std::string> link_names(hid_t group, const Where& where) {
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

struct FieldToWrite {
  std::string name;
  std::span<const double> data;
  int components;
  bool per_node;  // true: N rows, false: M rows; only checked against the mesh for built-ins
  bool check_rows;
};


}  // namespace detail

using namespace detail;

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
  int m_restart_slot = -1;              // slot of the current restart mark (-1: none yet)
  std::int64_t m_restart_sequence = 0;  // restart states written to the file so far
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

}  // namespace lamiflow::reports
