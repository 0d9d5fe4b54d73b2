/// \file results_restart.cpp
/// The restart state in results.h5 (reports/README.md "Restart") and the writer that
/// continues a run's file from it.
///
/// Two slots, /restart/slot0 and /restart/slot1, are written in turn, and the attribute
/// `complete` of /restart (int64[5], RestartMark) names the one last written whole. Why two
/// slots in results.h5 rather than a group per frame or a file of its own: the file keeps the
/// frames and the state they go on from together (no pair of files that can disagree), its
/// size stays that of two states however many frames a run writes (a slot's datasets have
/// fixed sizes and are rewritten in place), and the commit is one small in-place write: the
/// slot's data are flushed first, then the mark, so a process killed at any point leaves the
/// previous mark and the slot it names intact. What no layout inside HDF5 1.10 covers is a
/// kill in the midst of HDF5's own flush of its metadata (a few writes of a few KiB each).
#include <hdf5.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "core/simulation.hpp"
#include "reports/results_file.hpp"
#include "reports/results_file_detail.hpp"

namespace lamiflow::reports {

namespace {

const char* const k_mark_attribute = "complete";
const char* const k_slot_mark = "mark";  // per slot: frames, history samples, step, sequence

std::string slot_name(int slot) { return "slot" + std::to_string(slot); }

// Writes `values` as the 1-D dataset `name` of `group`: in place where it exists with this
// size and type (a slot is rewritten at every frame without new space), else anew.
template <class T>
void put_dataset(hid_t group, const std::string& name, hid_t file_type, hid_t memory_type, const std::vector<T>& values,
                 const Where& where) {
  const Where target = where.child(name);
  if (link_exists(group, name, where)) {
    Handle d = target.own(H5Dopen2(group, name.c_str(), H5P_DEFAULT), H5Dclose, "cannot open dataset");
    Handle space = target.own(H5Dget_space(d.get()), H5Sclose, "cannot read dataspace");
    Handle type = target.own(H5Dget_type(d.get()), H5Tclose, "cannot read datatype");
    const hssize_t n = H5Sget_simple_extent_npoints(space.get());
    if (n == static_cast<hssize_t>(values.size()) && H5Tequal(type.get(), file_type) > 0) {
      if (!values.empty())
        target.check(H5Dwrite(d.get(), memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()), "cannot write dataset");
      return;
    }
    d.reset();
    target.check(H5Ldelete(group, name.c_str(), H5P_DEFAULT), "cannot replace dataset");
  }
  const std::array<hsize_t, 1> dims{values.size()};
  write_dataset(group, name, file_type, memory_type, values.data(), dims, where, false, false);
}

Handle open_or_create_group(hid_t location, const std::string& name, const Where& where) {
  return link_exists(location, name, where) ? open_group(location, name, where.child(name))
                                            : create_group(location, name, where.child(name));
}

// The mark: a fixed-size attribute rewritten in place (no new space once it exists).
void write_mark(hid_t group, const std::array<std::int64_t, 5>& v, const Where& where) {
  const htri_t exists = H5Aexists(group, k_mark_attribute);
  if (exists < 0) where.fail("cannot check whether attribute 'complete' exists");
  Handle attribute;
  if (exists > 0) {
    attribute = where.own(H5Aopen(group, k_mark_attribute, H5P_DEFAULT), H5Aclose, "cannot open attribute 'complete'");
  } else {
    const hsize_t n = v.size();
    Handle space = where.own(H5Screate_simple(1, &n, nullptr), H5Sclose, "cannot create dataspace");
    attribute = where.own(H5Acreate2(group, k_mark_attribute, H5T_STD_I64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT),
                          H5Aclose, "cannot create attribute 'complete'");
  }
  where.check(H5Awrite(attribute.get(), H5T_NATIVE_INT64, v.data()), "cannot write attribute 'complete'");
}

RestartMark read_mark(hid_t file, const Where& root) {
  RestartMark m;
  if (!link_exists(file, k_restart_group, root)) return m;
  const Where where = root.child(k_restart_group);
  Handle group = open_group(file, k_restart_group, where);
  const htri_t exists = H5Aexists(group.get(), k_mark_attribute);
  if (exists < 0) where.fail("cannot check whether attribute 'complete' exists");
  if (exists == 0) return m;
  Handle attribute = where.own(H5Aopen(group.get(), k_mark_attribute, H5P_DEFAULT), H5Aclose, "cannot open attribute 'complete'");
  Handle space = where.own(H5Aget_space(attribute.get()), H5Sclose, "cannot read attribute 'complete'");
  if (H5Sget_simple_extent_npoints(space.get()) != 5) where.fail("attribute 'complete' does not hold 5 values");
  std::array<std::int64_t, 5> v{};
  where.check(H5Aread(attribute.get(), H5T_NATIVE_INT64, v.data()), "cannot read attribute 'complete'");
  if (v[0] != 0 && v[0] != 1) where.fail("attribute 'complete' names slot " + std::to_string(v[0]));
  m.slot = static_cast<int>(v[0]);
  m.frames = v[1];
  m.history_samples = v[2];
  m.step = v[3];
  m.sequence = v[4];
  return m;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// ResultsWriter: the restart state, and continuing a run's file

void ResultsWriter::write_restart(const SimulationState& state, const RestartMark& at) {
  ErrorSilencer silencer;
  Impl& impl = *m_impl;
  const Where where = impl.where(std::string("/") + k_restart_group);
  for (const auto& [name, v] : state.reals) {
    check_object_name(name, where.child(name));
    if (name == k_slot_mark || state.ints.count(name)) where.child(name).fail("field name used twice");
  }
  for (const auto& [name, v] : state.ints) {
    check_object_name(name, where.child(name));
    if (name == k_slot_mark) where.child(name).fail("field name used twice");
  }
  impl.check_writable(where);
  // Once both slots exist, a state is rewritten in place: only the mark may need room.
  std::uint64_t bytes = 8192;
  if (impl.m_restart_sequence < 2) {
    for (const auto& [name, v] : state.reals) bytes += 8 * v.size() + 2048;
    for (const auto& [name, v] : state.ints) bytes += 8 * v.size() + 2048;
  }
  impl.ensure_room(bytes, where);
  BrokenOnThrow broken_on_throw(impl.m_broken);
  const int slot = impl.m_restart_slot == 0 ? 1 : 0;
  const std::int64_t sequence = impl.m_restart_sequence + 1;
  Handle group = open_or_create_group(impl.m_file.get(), k_restart_group, impl.where("/"));
  {
    const Where sw = where.child(slot_name(slot));
    Handle sg = open_or_create_group(group.get(), slot_name(slot), where);
    for (const auto& [name, v] : state.reals) put_dataset(sg.get(), name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, v, sw);
    for (const auto& [name, v] : state.ints) put_dataset(sg.get(), name, H5T_STD_I64LE, H5T_NATIVE_INT64, v, sw);
    const std::vector<std::int64_t> mark{at.frames, at.history_samples, at.step, sequence};
    put_dataset(sg.get(), k_slot_mark, H5T_STD_I64LE, H5T_NATIVE_INT64, mark, sw);
  }
  fault_point("restart");
  impl.flush(where);  // the slot's data are in the file before the mark names them
  write_mark(group.get(), {slot, at.frames, at.history_samples, at.step, sequence}, where);
  group.reset();
  impl.flush(where);
  impl.m_restart_slot = slot;
  impl.m_restart_sequence = sequence;
}

ResultsWriter::ResultsWriter(const std::string& path, const RestartMark& from) : m_impl(std::make_unique<Impl>()) {
  ErrorSilencer silencer;
  Impl& impl = *m_impl;
  impl.m_path = path;
  const Where root = impl.where("/");
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  impl.m_dir = parent.empty() ? "." : parent.string();
  if (const char* e = std::getenv("LAMIFLOW_RESULTS_ROOM_CHECK"); e != nullptr && std::string(e) == "off")
    impl.m_room_check = false;
  impl.m_file = root.own(H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT), H5Fclose,
                         "cannot open the file to continue its run");
  if (from.slot != 0 && from.slot != 1) root.fail("no restart state to continue from");
  // Frames past the restart state: the run writes them again.
  const Where fw = root.child(k_frames_group);
  impl.m_frames = open_group(impl.m_file.get(), k_frames_group, fw);
  for (const std::string& name : link_names(impl.m_frames.get(), fw)) {
    const bool numbered = !name.empty() && name.find_first_not_of("0123456789") == std::string::npos;
    if (numbered && std::stoll(name) < from.frames) continue;
    fw.child(name).check(H5Ldelete(impl.m_frames.get(), name.c_str(), H5P_DEFAULT), "cannot remove the frame");
  }
  for (std::int64_t k = 0; k < from.frames; ++k)
    if (!link_exists(impl.m_frames.get(), frame_name(static_cast<int>(k)), fw))
      fw.child(frame_name(static_cast<int>(k))).fail("frame missing: the restart state needs it");
  impl.m_frames_written = static_cast<int>(from.frames);
  {
    const Where mw = root.child(k_mesh_group);
    std::vector<hsize_t> dims;
    Handle mesh = open_group(impl.m_file.get(), k_mesh_group, mw);
    read_dataset<double>(mesh.get(), "nodes", H5T_NATIVE_DOUBLE, &dims, mw);
    impl.m_node_count = dims.empty() ? 0 : dims[0];
    read_dataset<std::int64_t>(mesh.get(), "hexahedra", H5T_NATIVE_INT64, &dims, mw);
    impl.m_element_count = dims.empty() ? 0 : dims[0];
    impl.m_mesh_written = true;
  }
  // The history up to the state; write_history goes on from there.
  const Where hw = root.child(k_history_group);
  if (link_exists(impl.m_file.get(), k_history_group, root)) {
    impl.m_history = open_group(impl.m_file.get(), k_history_group, hw);
    for (const std::string& name : link_names(impl.m_history.get(), hw)) {
      const Where target = hw.child(name);
      Impl::HistorySet set;
      set.written = read_dataset<double>(impl.m_history.get(), name, H5T_NATIVE_DOUBLE, nullptr, hw);
      if (set.written.size() < static_cast<std::size_t>(from.history_samples))
        target.fail(std::to_string(set.written.size()) + " samples, the restart state needs " +
                    std::to_string(from.history_samples));
      set.written.resize(static_cast<std::size_t>(from.history_samples));
      set.dataset = target.own(H5Dopen2(impl.m_history.get(), name.c_str(), H5P_DEFAULT), H5Dclose, "cannot open dataset");
      const hsize_t size = set.written.size();
      target.check(H5Dset_extent(set.dataset.get(), &size), "cannot resize dataset");
      impl.m_history_sets.emplace(name, std::move(set));
    }
  } else if (from.history_samples > 0) {
    hw.fail("missing: the restart state needs " + std::to_string(from.history_samples) + " samples");
  }
  // The records of the run's end: written again when the continued run ends.
  if (link_exists(impl.m_file.get(), k_failure_group, root))
    root.child(k_failure_group).check(H5Ldelete(impl.m_file.get(), k_failure_group, H5P_DEFAULT), "cannot remove");
  for (const char* a : {"status_message", "steps", "wall_seconds"}) {
    const htri_t exists = H5Aexists(impl.m_file.get(), a);
    if (exists < 0) root.fail(std::string("cannot check whether attribute '") + a + "' exists");
    if (exists > 0) root.check(H5Adelete(impl.m_file.get(), a), "cannot remove an attribute of the run's end");
  }
  impl.m_restart_slot = from.slot;
  impl.m_restart_sequence = from.sequence;
  impl.flush(root);
}

// ---------------------------------------------------------------------------------------------
// ResultsReader

RestartMark ResultsReader::restart_mark() const {
  ErrorSilencer silencer;
  return read_mark(m_impl->m_file.get(), m_impl->where("/"));
}

SimulationState ResultsReader::restart_state(const RestartMark& mark) const {
  ErrorSilencer silencer;
  const Impl& impl = *m_impl;
  const Where where = impl.where(std::string("/") + k_restart_group + "/" + slot_name(mark.slot));
  if (mark.slot != 0 && mark.slot != 1) where.fail("no restart state in this file");
  Handle group = open_group(impl.m_file.get(), k_restart_group, impl.where(std::string("/") + k_restart_group));
  if (!link_exists(group.get(), slot_name(mark.slot), where)) where.fail("the slot the mark names is missing");
  Handle slot = open_group(group.get(), slot_name(mark.slot), where);
  SimulationState st;
  bool marked = false;
  for (const std::string& name : link_names(slot.get(), where)) {
    const Where target = where.child(name);
    Handle d = target.own(H5Dopen2(slot.get(), name.c_str(), H5P_DEFAULT), H5Dclose, "cannot open dataset");
    Handle type = target.own(H5Dget_type(d.get()), H5Tclose, "cannot read datatype");
    const H5T_class_t cls = H5Tget_class(type.get());
    d.reset();
    if (cls == H5T_FLOAT) {
      st.reals[name] = read_dataset<double>(slot.get(), name, H5T_NATIVE_DOUBLE, nullptr, where);
    } else if (cls == H5T_INTEGER) {
      std::vector<std::int64_t> v = read_dataset<std::int64_t>(slot.get(), name, H5T_NATIVE_INT64, nullptr, where);
      if (name != k_slot_mark) {
        st.ints[name] = std::move(v);
        continue;
      }
      // The slot's own copy of its mark, a guard: the mark and the slot it names are written by
      // separate flushes and must agree.
      marked = v == std::vector<std::int64_t>{mark.frames, mark.history_samples, mark.step, mark.sequence};
      if (!marked) target.fail("the slot does not hold the state the mark names (a later write was cut short)");
    } else {
      target.fail("neither float64 nor int64");
    }
  }
  if (!marked) where.fail("the slot has no mark");
  return st;
}

}  // namespace lamiflow::reports
