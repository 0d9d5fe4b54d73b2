#include "reports/results_file.hpp"

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

// The unit-test target does not get HDF5's include directory (lamiflow_reports links HDF5
// privately), so fall back to declaring the one C function these tests use.
#if __has_include(<hdf5.h>)
#include <hdf5.h>
#else
extern "C" ssize_t H5Fget_obj_count(std::int64_t file_id, unsigned types);
constexpr unsigned H5F_OBJ_ALL = 0x001F;
#endif

namespace {

using lamiflow::reports::FailureInfo;
using lamiflow::reports::FrameView;
using lamiflow::reports::MeshView;
using lamiflow::reports::ResultsReader;
using lamiflow::reports::ResultsWriter;

// Identifiers open in the HDF5 library, over all files.
long open_hdf5_objects() { return static_cast<long>(H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL)); }

// A file name in the test temporary directory, removed before and after the test.
class TempFile {
 public:
  explicit TempFile(const std::string& stem) {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    m_path = (std::filesystem::path(::testing::TempDir()) /
              ("lamiflow_" + stem + "_" + info->name() + "_" + std::to_string(::getpid()) + ".h5"))
                 .string();
    std::filesystem::remove(m_path);
  }
  ~TempFile() {
    std::error_code error;
    std::filesystem::remove(m_path, error);
  }
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;
  const std::string& path() const { return m_path; }

 private:
  std::string m_path;
};

// Two hexahedra sharing a face: 12 nodes.
struct SmallMesh {
  std::vector<double> nodes;
  std::vector<std::int64_t> hexahedra{0, 1, 4, 3, 6, 7, 10, 9, 1, 2, 5, 4, 7, 8, 11, 10};
  std::vector<std::int32_t> material{0, 1};
  std::vector<std::int32_t> layer{3, 4};

  SmallMesh() {
    for (int z = 0; z < 2; ++z)
      for (int y = 0; y < 2; ++y)
        for (int x = 0; x < 3; ++x) {
          nodes.push_back(1.5 * x);
          nodes.push_back(2.0 * y + 0.1);
          nodes.push_back(0.25 * z);
        }
  }
  MeshView view() const { return {nodes, hexahedra, material, layer, {"wft_pa6", "lft_pa6"}}; }
};

std::vector<double> sequence(std::size_t n, double start, double step) {
  std::vector<double> values(n);
  for (std::size_t i = 0; i < n; ++i) values[i] = start + step * static_cast<double>(i);
  return values;
}

int run_shell(const std::string& command) {
  const int status = std::system(command.c_str());
  if (status == -1 || !WIFEXITED(status)) return -1;
  return WEXITSTATUS(status);
}

bool h5py_available() {
  return run_shell("/usr/bin/python3 -c 'import h5py' >/dev/null 2>&1") == 0;
}

// Everything the round-trip test writes, kept for comparison.
struct RoundTripData {
  SmallMesh mesh;
  std::vector<double> positions = sequence(36, 0.0, 0.125);
  std::vector<double> velocities = sequence(36, -1.0, 1.0 / 3.0);
  std::vector<double> orientation = sequence(12, 0.1, 0.05);
  std::vector<double> stress = sequence(12, -5.0, 0.7);
  std::vector<double> pressure{1.25, -2.5};
  std::vector<double> jacobian{0.999, 1.001};
  std::vector<double> viscosity{1.0e3, 2.5e4};
  std::vector<double> damage{0.0, 0.5};
  std::vector<double> normals = sequence(36, 2.0, -0.01);
  std::vector<double> positions_2 = sequence(36, 1.0, 0.5);
  std::vector<double> stress_3 = sequence(12, 3.0, -0.25);
  std::map<std::string, std::vector<double>> history_1{
      {"time", {0.0, 0.1}}, {"kinetic_energy", {0.0, 1.5}}, {"press_force", {0.0, -2.0}}};
  std::map<std::string, std::vector<double>> history_2{
      {"time", {0.0, 0.1, 0.2, 0.3}},
      {"kinetic_energy", {0.0, 1.5, 2.25, 3.0}},
      {"press_force", {0.0, -2.0, -4.5, -8.0}}};
  FailureInfo failure{"negative jacobian in element 1", 1234, 1, 0.25, {1.0, 2.0, 3.0}};
  std::string title = "Plate 2x1 \xc3\xa9preuve";  // UTF-8
  std::string case_text;

  RoundTripData() {
    for (int i = 0; i < 20000; ++i) case_text += "line " + std::to_string(i) + " = 1.0\n";
  }

  void write(const std::string& path) const {
    ResultsWriter writer(path);
    writer.write_attribute("title", title);
    writer.write_attribute("case", case_text);
    writer.write_mesh(mesh.view());

    FrameView full;
    full.time = 0.0;
    full.positions = positions;
    full.velocities = velocities;
    full.orientation = orientation;
    full.stress = stress;
    full.pressure = pressure;
    full.jacobian = jacobian;
    full.viscosity = viscosity;
    full.extra["damage"] = {damage, 1};
    full.extra["normals"] = {normals, 3};
    writer.write_frame(full);

    FrameView positions_only;
    positions_only.time = 0.5;
    positions_only.positions = positions_2;
    writer.write_frame(positions_only);
    writer.write_history(history_1);

    FrameView stress_only;
    stress_only.time = 1.0;
    stress_only.stress = stress_3;
    writer.write_frame(stress_only);
    writer.write_history(history_2);
    writer.write_failure(failure);
    EXPECT_EQ(writer.frames_written(), 3);
  }
};

TEST(ResultsFile, RoundTripIsExact) {
  const TempFile file("roundtrip");
  const std::string& path = file.path();
  const RoundTripData data;
  data.write(path);

  ResultsReader reader(path);
  EXPECT_EQ(reader.mesh_nodes(), data.mesh.nodes);
  EXPECT_EQ(reader.mesh_hexahedra(), data.mesh.hexahedra);
  EXPECT_EQ(reader.mesh_int("material"), data.mesh.material);
  EXPECT_EQ(reader.mesh_int("layer"), data.mesh.layer);

  ASSERT_EQ(reader.frame_count(), 3);
  EXPECT_EQ(reader.frame_time(0), 0.0);
  EXPECT_EQ(reader.frame_time(1), 0.5);
  EXPECT_EQ(reader.frame_time(2), 1.0);

  const auto expect_field = [&](int k, const std::string& name, const std::vector<double>& values,
                                std::size_t rows, std::size_t cols) {
    SCOPED_TRACE("frame " + std::to_string(k) + " field " + name);
    std::size_t read_rows = 0;
    std::size_t read_cols = 0;
    EXPECT_TRUE(reader.has_frame_field(k, name));
    EXPECT_EQ(reader.frame_field(k, name, &read_rows, &read_cols), values);
    EXPECT_EQ(read_rows, rows);
    EXPECT_EQ(read_cols, cols);
  };
  expect_field(0, "positions", data.positions, 12, 3);
  expect_field(0, "velocities", data.velocities, 12, 3);
  expect_field(0, "orientation", data.orientation, 2, 6);
  expect_field(0, "stress", data.stress, 2, 6);
  expect_field(0, "pressure", data.pressure, 2, 1);
  expect_field(0, "jacobian", data.jacobian, 2, 1);
  expect_field(0, "viscosity", data.viscosity, 2, 1);
  expect_field(0, "damage", data.damage, 2, 1);
  expect_field(0, "normals", data.normals, 12, 3);
  expect_field(1, "positions", data.positions_2, 12, 3);
  expect_field(2, "stress", data.stress_3, 2, 6);
  EXPECT_FALSE(reader.has_frame_field(2, "positions"));

  EXPECT_EQ(reader.history_names(),
            (std::vector<std::string>{"kinetic_energy", "press_force", "time"}));
  for (const auto& [name, values] : data.history_2) EXPECT_EQ(reader.history(name), values);

  EXPECT_EQ(reader.attribute("title"), data.title);
  EXPECT_EQ(reader.attribute("case"), data.case_text);
  EXPECT_EQ(reader.attribute("absent"), "");

  ASSERT_TRUE(reader.has_failure());
  const FailureInfo failure = reader.failure();
  EXPECT_EQ(failure.message, data.failure.message);
  EXPECT_EQ(failure.step, data.failure.step);
  EXPECT_EQ(failure.element, data.failure.element);
  EXPECT_EQ(failure.time, data.failure.time);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(failure.position[i], data.failure.position[i]);
}

TEST(ResultsFile, FrameWithOnlyPositionsHasNoStress) {
  const TempFile file("positions_only");
  const std::string& path = file.path();
  const SmallMesh mesh;
  {
    ResultsWriter writer(path);
    writer.write_mesh(mesh.view());
    FrameView frame;
    frame.time = 0.125;
    frame.positions = mesh.nodes;
    writer.write_frame(frame);
  }
  ResultsReader reader(path);
  ASSERT_EQ(reader.frame_count(), 1);
  EXPECT_TRUE(reader.has_frame_field(0, "positions"));
  EXPECT_FALSE(reader.has_frame_field(0, "stress"));
  EXPECT_FALSE(reader.has_frame_field(0, "velocities"));
  EXPECT_FALSE(reader.has_failure());
  EXPECT_THROW(reader.frame_field(0, "stress"), std::runtime_error);
}

TEST(ResultsFile, RepeatedHistoryRewritesKeepTheFileSmall) {
  const TempFile file("history");
  const std::string& path = file.path();
  std::map<std::string, std::vector<double>> history;
  {
    ResultsWriter writer(path);
    for (int call = 1; call <= 200; ++call) {
      for (const char* name : {"time", "kinetic_energy", "internal_energy", "press_force",
                               "press_gap", "mass_scaling"}) {
        std::vector<double>& values = history[name];
        for (int i = 0; i < 25; ++i) values.push_back(std::sin(0.01 * values.size()) + call);
      }
      history["time"][0] = call;  // an early entry changes: the whole series must be rewritten
      writer.write_history(history);
    }
  }
  EXPECT_LT(std::filesystem::file_size(path), 2u * 1024u * 1024u);
  ResultsReader reader(path);
  for (const auto& [name, values] : history) {
    EXPECT_EQ(reader.history(name).size(), 5000u);
    EXPECT_EQ(reader.history(name), values) << name;
  }
}

TEST(ResultsFile, HistoryCanShrinkAndDropSeries) {
  const TempFile file("history_shrink");
  const std::string& path = file.path();
  {
    ResultsWriter writer(path);
    writer.write_history({{"a", sequence(3000, 0.0, 1.0)}, {"b", {1.0}}});
    writer.write_history({{"a", sequence(10, 0.0, 1.0)}});
  }
  ResultsReader reader(path);
  EXPECT_EQ(reader.history_names(), std::vector<std::string>{"a"});
  EXPECT_EQ(reader.history("a"), sequence(10, 0.0, 1.0));
  EXPECT_THROW(reader.history("b"), std::runtime_error);
}

TEST(ResultsFile, MissingFileThrowsWithPath) {
  const std::string path = "/nonexistent_lamiflow_dir/results.h5";
  try {
    ResultsReader reader(path);
    FAIL() << "expected an exception";
  } catch (const std::runtime_error& error) {
    EXPECT_NE(std::string(error.what()).find(path), std::string::npos) << error.what();
  }
  try {
    ResultsWriter writer(path);
    FAIL() << "expected an exception";
  } catch (const std::runtime_error& error) {
    EXPECT_NE(std::string(error.what()).find(path), std::string::npos) << error.what();
  }
}

TEST(ResultsFile, ErrorsNameFileAndObject) {
  const TempFile file("errors");
  const std::string& path = file.path();
  const SmallMesh mesh;
  ResultsWriter writer(path);
  writer.write_mesh(mesh.view());
  const std::vector<double> bad(7, 1.0);
  FrameView frame;
  frame.stress = bad;
  try {
    writer.write_frame(frame);
    FAIL() << "expected an exception";
  } catch (const std::runtime_error& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find(path), std::string::npos) << message;
    EXPECT_NE(message.find("/frames/000000/stress"), std::string::npos) << message;
  }
  EXPECT_EQ(writer.frames_written(), 0);
  FrameView good;
  good.positions = mesh.nodes;
  writer.write_frame(good);
  EXPECT_EQ(writer.frames_written(), 1);
  EXPECT_THROW(writer.write_mesh(mesh.view()), std::runtime_error);
  EXPECT_THROW(writer.write_history({{"a/b", {1.0}}}), std::runtime_error);

  ResultsReader reader(path);
  EXPECT_EQ(reader.frame_count(), 1);
  try {
    reader.frame_time(5);
    FAIL() << "expected an exception";
  } catch (const std::runtime_error& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find(path), std::string::npos) << message;
    EXPECT_NE(message.find("/frames/000005"), std::string::npos) << message;
  }
}

TEST(ResultsFile, NoIdentifiersLeakAfterWriterAndReaderAreDestroyed) {
  const TempFile file("leaks");
  const std::string& path = file.path();
  const long before = open_hdf5_objects();
  RoundTripData().write(path);
  EXPECT_EQ(open_hdf5_objects(), before);
  {
    ResultsReader reader(path);
    EXPECT_GT(open_hdf5_objects(), before);
    reader.frame_field(0, "stress");
    reader.history_names();
    reader.failure();
    EXPECT_THROW(reader.frame_field(7, "stress"), std::runtime_error);
    EXPECT_THROW(reader.mesh_int("missing"), std::runtime_error);
    EXPECT_EQ(open_hdf5_objects(), before + 1);  // only the file itself
  }
  EXPECT_EQ(open_hdf5_objects(), before);
  // HDF5 refuses to truncate a file it still holds open, so this also proves both were closed.
  EXPECT_NO_THROW(ResultsWriter{path});
}

TEST(ResultsFile, IndependentReaderH5pyReadsTheFile) {
  if (!h5py_available()) {
    GTEST_SKIP() << "/usr/bin/python3 cannot import h5py; interoperability not checked";
  }
  const TempFile file("h5py");
  const std::string& path = file.path();
  RoundTripData().write(path);
  // Single quotes delimit the shell argument, so the script uses double quotes only.
  const std::string script =
      "import sys, h5py\n"
      "f = h5py.File(sys.argv[1], \"r\")\n"
      "assert f[\"mesh/hexahedra\"].shape == (2, 8), f[\"mesh/hexahedra\"].shape\n"
      "assert f[\"mesh/hexahedra\"][1, 7] == 10\n"
      "assert f[\"mesh/nodes\"].shape == (12, 3)\n"
      "assert f[\"frames/000001\"].attrs[\"time\"] == 0.5\n"
      "assert f[\"frames/000000/stress\"].shape == (2, 6)\n"
      "assert f[\"frames/000000/damage\"].shape == (2,)\n"
      "assert \"stress\" not in f[\"frames/000001\"]\n"
      "assert f[\"mesh\"].attrs[\"material_names\"] == \"wft_pa6,lft_pa6\"\n"
      "assert f[\"history/time\"].shape == (4,)\n"
      "assert f[\"failure\"].attrs[\"step\"] == 1234\n"
      "assert f.attrs[\"title\"].startswith(\"Plate\")\n";
  EXPECT_EQ(run_shell("/usr/bin/python3 -c '" + script + "' '" + path + "'"), 0);
}

TEST(ResultsFile, LargeFrameWritesQuickly) {
  const std::size_t elements = 200000;
  const std::size_t nodes = 230000;
  std::mt19937_64 random(42);
  std::normal_distribution<double> noise(0.0, 1.0);
  const auto field = [&](std::size_t n, double scale, double offset) {
    std::vector<double> values(n);
    for (std::size_t i = 0; i < n; ++i) {
      values[i] = offset + scale * (std::sin(1e-4 * static_cast<double>(i)) + 1e-3 * noise(random));
    }
    return values;
  };
  const std::vector<double> positions = field(nodes * 3, 100.0, 0.0);
  const std::vector<double> velocities = field(nodes * 3, 50.0, 0.0);
  const std::vector<double> orientation = field(elements * 6, 0.3, 0.3);
  const std::vector<double> stress = field(elements * 6, 20.0, 0.0);
  const std::vector<double> pressure = field(elements, 5.0, 0.0);
  const std::vector<double> jacobian = field(elements, 0.01, 1.0);
  const std::vector<double> viscosity = field(elements, 1e3, 2e3);
  FrameView frame;
  frame.positions = positions;
  frame.velocities = velocities;
  frame.orientation = orientation;
  frame.stress = stress;
  frame.pressure = pressure;
  frame.jacobian = jacobian;
  frame.viscosity = viscosity;

  const TempFile file("large");
  const std::string& path = file.path();
  ResultsWriter writer(path);
  double best = 1e30;
  for (int i = 0; i < 3; ++i) {
    frame.time = i;
    const auto start = std::chrono::steady_clock::now();
    writer.write_frame(frame);
    best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
                              .count());
  }
  std::printf("[ results  ] frame of %zu elements / %zu nodes: best %.3f s, file %.1f MB\n",
              elements, nodes, best,
              static_cast<double>(std::filesystem::file_size(path)) / 1048576.0);
  RecordProperty("frame_write_seconds", std::to_string(best));
  // Timing is reported, not asserted (benchmarks are not timed tests); the frames must be written.
  EXPECT_EQ(writer.frames_written(), 3);
}

}  // namespace

namespace {

TEST(ResultsFile, StatusIsWrittenInPlaceAndReadBack) {
  TempFile file("status");
  {
    ResultsWriter w(file.path());
    w.write_status(lamiflow::reports::k_status_running);
    EXPECT_EQ(ResultsReader(file.path()).status(), "running");
    const auto size = std::filesystem::file_size(file.path());
    w.write_status(lamiflow::reports::k_status_interrupted);
    // The fixed-size status is rewritten where it is: the file does not grow.
    EXPECT_EQ(std::filesystem::file_size(file.path()), size);
    w.write_status(lamiflow::reports::k_status_failed, "disk full");
    EXPECT_FALSE(w.broken());
  }
  ResultsReader r(file.path());
  EXPECT_EQ(r.status(), "failed");
  EXPECT_EQ(r.attribute("status_message"), "disk full");
}

TEST(ResultsFile, FilesWithoutAStatusAreRunningUntilTheirEndIsRecorded) {
  TempFile file("legacy_status");
  {
    ResultsWriter w(file.path());
    EXPECT_EQ(ResultsReader(file.path()).status(), "running");
    w.write_attribute("steps", "10");
  }
  EXPECT_EQ(ResultsReader(file.path()).status(), "completed");
}

TEST(ResultsFile, FailureRecordKeepsItsKind) {
  TempFile file("failure_kind");
  {
    ResultsWriter w(file.path());
    FailureInfo f;
    f.message = "no room";
    f.kind = "io";
    w.write_failure(f);
  }
  EXPECT_EQ(ResultsReader(file.path()).failure().kind, "io");
}

}  // namespace
