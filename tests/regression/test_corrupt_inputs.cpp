/// Corrupt inputs to every command that reads them (README "Reliability"): truncated and
/// binary CSV (rheology, tensile), STL (binary cut short, ASCII garbage and cut short, NaN),
/// STEP (cut short, garbage), TOML case files (cut short, binary, huge numbers), results.h5
/// (cut short, garbage, a damaged mesh) given to report and history. None may crash: each is
/// an error naming the file, exit 2.
#include "tests/support/cli.hpp"
#include <gtest/gtest.h>
#include <hdf5.h>

#include <unistd.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

using lamiflow::test::Cmd;
Cmd run(const std::string& args) { return lamiflow::test::run_cli(args); }

const fs::path SRC = LAMIFLOW_SOURCE_DIR;

fs::path dir() {
  static const fs::path d = [] {
    const fs::path p = fs::temp_directory_path() / ("lamiflow_corrupt_" + std::to_string(::getpid()));
    fs::remove_all(p);
    fs::create_directories(p);
    return p;
  }();
  return d;
}

std::string read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

fs::path write_bytes(const std::string& name, const std::string& bytes) {
  const fs::path p = dir() / name;
  std::ofstream(p, std::ios::binary) << bytes;
  return p;
}

std::string garbage(std::size_t n, unsigned seed) {
  std::mt19937 g(seed);
  std::string s(n, '\0');
  for (char& c : s) c = static_cast<char>(g() & 0xff);
  return s;
}

/// Exit 2 (not a signal, not 0), the message names `file` (its name) and, when given, `what`.
void expect_clean_error(const Cmd& c, const fs::path& file, const std::string& what = "") {
  EXPECT_EQ(c.rc, 2) << c.out;
  EXPECT_NE(c.out.find(file.filename().string()), std::string::npos) << c.out;
  EXPECT_NE(c.out.find("error: "), std::string::npos) << c.out;
  if (!what.empty()) {
    EXPECT_NE(c.out.find(what), std::string::npos) << c.out;
  }
}

/// The ridge scene (a mesh tool) with its tool file replaced by `tool`.
fs::path ridge_with(const fs::path& tool) {
  std::string text = read_bytes(SRC / "templates/scenes/stability/ridge.toml");
  const std::string key = "file = \"ridge.stl\"";
  text.replace(text.find(key), key.size(), "file = \"" + tool.string() + "\"");
  return write_bytes("ridge_" + tool.stem().string() + ".toml", text);
}

}  // namespace

TEST(CorruptInputs, CsvCutShortOrBinaryIsAnErrorNamingTheFile) {
  const std::string rheo = read_bytes(SRC / "templates/data/rheometer/specimen_1.csv");
  const std::string tens = read_bytes(SRC / "templates/data/tensile/wft_0deg_1.csv");
  // Cut inside a row: its last number would be another number ("4.29" for "4.2919007e-03").
  const fs::path r_cut = write_bytes("rheo_cut.csv", rheo.substr(0, 5003));
  const fs::path t_cut = write_bytes("tensile_cut.csv", tens.substr(0, 5000));
  const fs::path r_bin = write_bytes("rheo_binary.csv", garbage(3000, 1));
  const fs::path t_bin = write_bytes("tensile_binary.csv", tens.substr(0, 2000) + std::string(64, '\0') + tens.substr(2000));
  const fs::path r_empty = write_bytes("rheo_empty.csv", "");
  for (const fs::path& f : {r_cut, r_bin, r_empty}) expect_clean_error(run("rheology " + f.string()), f);
  const std::string others = " " + (SRC / "templates/data/tensile/wft_45deg_1.csv").string();
  for (const fs::path& f : {t_cut, t_bin}) expect_clean_error(run("tensile " + f.string() + others), f);
  expect_clean_error(run("tensile " + t_cut.string() + others), t_cut, "cut short");
  expect_clean_error(run("rheology " + r_bin.string()), r_bin, "not a text (CSV) file");
  // The complete files still read.
  EXPECT_EQ(run("tensile " + (SRC / "templates/data/tensile/wft_0deg_1.csv").string() + others).rc, 0);
}

TEST(CorruptInputs, StlCutShortGarbageOrNonFiniteIsAnErrorNamingTheFile) {
  const std::string stl = read_bytes(SRC / "templates/scenes/stability/ridge.stl");
  const std::string ascii = "solid t\n facet normal 0 0 1\n  outer loop\n   vertex -10 -10 0\n   vertex 10 -10 0\n   vertex 10 10 0\n"
                            "  endloop\n endfacet\n facet normal 0 0 1\n  outer loop\n   vertex -10 -10 0\n   vertex 10 10 0\n";
  std::string nan_bin = stl;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(nan_bin.data() + 84 + 12, &nan, 4);  // the first vertex's x
  const fs::path cut = write_bytes("bin_cut.stl", stl.substr(0, 600));
  const fs::path junk = write_bytes("junk.stl", garbage(2000, 2));
  const fs::path text = write_bytes("text.stl", "solid x\nthis is not an STL file at all\nendsolid x\n");
  const fs::path acut = write_bytes("ascii_cut.stl", ascii);
  const fs::path anan = write_bytes("ascii_nan.stl", "solid t\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1e999 0 0\n");
  const fs::path bnan = write_bytes("bin_nan.stl", nan_bin);
  for (const fs::path& f : {cut, junk, text, acut, anan, bnan}) {
    const fs::path c = ridge_with(f);
    expect_clean_error(run("check " + c.string()), f);
  }
  expect_clean_error(run("check " + ridge_with(cut).string()), cut, "cut short or damaged");
  expect_clean_error(run("check " + ridge_with(acut).string()), acut, "cut short");
  expect_clean_error(run("check " + ridge_with(bnan).string()), bnan, "non-finite vertex");
  // The scene itself reads.
  EXPECT_EQ(run("check " + ridge_with(SRC / "templates/scenes/stability/ridge.stl").string()).rc, 0);
}

TEST(CorruptInputs, StepCutShortOrGarbageIsAnErrorNamingTheFile) {
  const fs::path cut = write_bytes("cut.step", "ISO-10303-21;\nHEADER;\nFILE_DESCRIPTION((''),'2;1');\nFILE_NAME('m.step','2024-01-01',");
  const fs::path junk = write_bytes("junk.step", garbage(3000, 3));
  for (const fs::path& f : {cut, junk}) expect_clean_error(run("check " + ridge_with(f).string()), f, "cannot be read as STEP");
}

TEST(CorruptInputs, CaseFilesCutShortBinaryOrWithHugeNumbersAreErrorsNamingTheFile) {
  const std::string scene = read_bytes(SRC / "templates/scenes/squeeze_disk.toml");
  const auto with = [&](const std::string& from, const std::string& to) {
    std::string s = scene;
    s.replace(s.find(from), from.size(), to);
    return s;
  };
  const fs::path cut = write_bytes("cut.toml", scene.substr(0, 700));              // inside a key
  const fs::path cut2 = write_bytes("cut_line.toml", scene.substr(0, 1234));       // at a line: valid TOML, end_time missing
  const fs::path bin = write_bytes("binary.toml", garbage(3000, 4));
  const fs::path nul = write_bytes("nul.toml", std::string(16, '\0'));
  const fs::path big_int = write_bytes("big_int.toml", with("divisions = 2", "divisions = 99999999999999999999999"));
  const fs::path big_float = write_bytes("big_float.toml", with("velocity = -1.0", "velocity = -1e999"));
  const fs::path max_int = write_bytes("max_int.toml", with("divisions = 2", "divisions = 9223372036854775807"));
  const fs::path big_radius = write_bytes("big_radius.toml", with("radius = 20.0", "radius = 1e308"));
  for (const fs::path& f : {cut, cut2, bin, nul, big_int, big_float, max_int, big_radius}) {
    expect_clean_error(run("check " + f.string()), f);
    const fs::path out = dir() / ("run_" + f.stem().string());
    const Cmd r = run("run " + f.string() + " -o " + out.string() + " -q");
    expect_clean_error(r, f);
    EXPECT_FALSE(fs::exists(out / "results.h5")) << f;
  }
}

TEST(CorruptInputs, ResultsFilesCutShortGarbageOrDamagedAreErrorsNamingTheFile) {
  // A finished run to damage.
  const fs::path good = dir() / "good_run";
  const Cmd g = run("run " + (SRC / "templates/scenes/single_element.toml").string() + " -o " + good.string() + " -q --no-report");
  ASSERT_EQ(g.rc, 0) << g.out;
  const std::string h5 = read_bytes(good / "results.h5");
  const auto make = [&](const std::string& name, const std::string& bytes) {
    const fs::path d = dir() / name;
    fs::create_directories(d);
    std::ofstream(d / "results.h5", std::ios::binary) << bytes;
    return d;
  };
  std::vector<fs::path> runs = {make("h5_cut_100", h5.substr(0, 100)), make("h5_cut_half", h5.substr(0, h5.size() / 2)),
                                make("h5_cut_end", h5.substr(0, h5.size() - 100)), make("h5_garbage", garbage(50000, 5)),
                                make("h5_empty", "")};
  // A damaged mesh: an element naming a node that does not exist (the report indexed with it
  // and crashed).
  const fs::path bad_mesh = make("h5_bad_mesh", h5);
  {
    const hid_t f = H5Fopen((bad_mesh / "results.h5").string().c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    ASSERT_GE(f, 0);
    const hid_t ds = H5Dopen2(f, "/mesh/hexahedra", H5P_DEFAULT);
    ASSERT_GE(ds, 0);
    std::vector<std::int64_t> hex(8);
    ASSERT_GE(H5Dread(ds, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, hex.data()), 0);
    hex[3] = 1000000000;
    ASSERT_GE(H5Dwrite(ds, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, hex.data()), 0);
    H5Dclose(ds);
    H5Fclose(f);
  }
  runs.push_back(bad_mesh);
  for (const fs::path& d : runs) {
    const Cmd r = run("report " + d.string() + " --no-images");
    expect_clean_error(r, d / "results.h5", "results.h5");
    EXPECT_NE(r.out.find(d.filename().string()), std::string::npos) << r.out;
    const Cmd h = run("history " + d.string());
    EXPECT_LT(h.rc, 128) << h.out;  // no crash (a damaged mesh does not concern the histories)
    if (d != bad_mesh) expect_clean_error(h, d / "results.h5", "results.h5");
  }
  {
    const Cmd r = run("report " + bad_mesh.string() + " --no-images");
    EXPECT_NE(r.out.find("/mesh/hexahedra: element 0 names node 1000000000"), std::string::npos) << r.out;
  }
}
