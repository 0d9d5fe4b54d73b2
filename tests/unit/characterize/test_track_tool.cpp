/// `lamiflow track`: 2-point tracking (seed Appendix A1) on image sequences the test renders:
/// two 40 px dots moving apart by a known strain, with blur, noise and holes inside the dots.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "optimize/characterize/csv_table.hpp"
#include "optimize/characterize/track_tool.hpp"
#include "tests/unit/characterization_data.hpp"

namespace fs = std::filesystem;
using namespace lamiflow;

namespace {

fs::path temp_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("lamiflow_track_test_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

/// Frame k: strain k * step about the midpoint, plus a rigid drift of the specimen in the grips
/// (0.37 px, 0.21 px per frame) and a sub-pixel start; returns the file names.
std::vector<std::string> write_sequence(const fs::path& dir, const std::string& ext, int frames, double step,
                                        test::DotImageSpec s, int bits = 8) {
  std::vector<std::string> files;
  const double cx = 0.5 * (s.x1 + s.x2), half = 0.5 * (s.x2 - s.x1);
  for (int k = 0; k < frames; ++k) {
    test::DotImageSpec f = s;
    const double e = k * step;
    f.x1 = cx - half * (1 + e) + 0.37 * k + 0.3;
    f.x2 = cx + half * (1 + e) + 0.37 * k + 0.3;
    f.y1 = s.y1 + 0.21 * k + 0.15;
    f.y2 = s.y2 + 0.21 * k + 0.15;
    f.seed = s.seed + 17 * k;
    const std::string p = (dir / fmt::format("frame_{:03d}{}", k, ext)).string();
    characterize::write_grey_image(test::dot_image(f), p, bits);
    files.push_back(p);
  }
  return files;
}

double max_strain_error(const std::vector<characterize::TrackRow>& rows, double step) {
  double e = 0.0;
  for (const auto& r : rows) e = std::max(e, std::abs(r.strain - r.frame * step));
  return e;
}

}  // namespace

// The requirement: strain error at most 2e-4 for 40 px dots with noise (sigma 4 grey
// levels of a 170 contrast), blur (sigma 1.5 px) and 3 holes of 6 px in each dot, dots 300 px
// apart, 11 frames up to 1 % strain, valley threshold per frame. The grey-weighted centroid
// measured 1.2e-4 when this test was written: noise, about 0.01 px rms on the distance (a
// 2.5 sigma error in the reference frame 0 is what shows); the binary (regionprops) centroid,
// which the seed uses, measured 4.5e-4 (its border pixels flip with the noise) and is
// asserted against 1e-3; both values are printed.
TEST(Track, StrainOfSyntheticDotsWithNoiseBlurAndHoles) {
  const fs::path d = temp_dir("png");
  const double step = 0.001;
  const auto files = write_sequence(d, ".png", 11, step, {});
  characterize::TrackOptions o;
  o.images = files;
  o.fps = 2.0;
  const auto rows = characterize::track_images(o);
  ASSERT_EQ(rows.size(), 11u);
  const double err = max_strain_error(rows, step);
  EXPECT_LE(err, 2e-4);
  EXPECT_NEAR(rows[4].time, 2.0, 1e-12);
  // Holes were filled: each dot has ~3 x 28 px of holes before blurring.
  EXPECT_GT(rows[0].dots.first.filled, 20);
  EXPECT_NEAR(rows[0].dots.first.diameter, 40.0, 2.0);
  o.centroid = "binary";
  const double err_bin = max_strain_error(characterize::track_images(o), step);
  EXPECT_LE(err_bin, 1e-3);
  std::printf("[ measured ] max strain error: grey centroid %.2e, binary centroid %.2e\n", err, err_bin);
}

// The same with 16-bit TIFF and with JPEG (lossy, quality 95), bright background with dark
// dots, and time stamps from a file. JPEG's block artefacts at the dot edges are larger than
// the noise: tolerance 2e-4 still holds (measured below 1e-4).
TEST(Track, TiffJpegDarkDotsAndTimeStamps) {
  const double step = 0.001;
  {
    const fs::path d = temp_dir("tif");
    const auto files = write_sequence(d, ".tif", 6, step, {}, 16);
    characterize::TrackOptions o;
    o.images = files;
    EXPECT_LE(max_strain_error(characterize::track_images(o), step), 2e-4);
  }
  {
    const fs::path d = temp_dir("jpg");
    test::DotImageSpec s;
    s.dark_dots = true;
    const auto files = write_sequence(d, ".jpg", 6, step, s);
    const fs::path t = d / "times.txt";
    std::ofstream(t) << "time\n0\n0.5\n1.25\n2\n3\n4.5\n";
    characterize::TrackOptions o;
    o.images = files;
    o.times = t.string();
    const auto rows = characterize::track_images(o);
    EXPECT_TRUE(rows[0].dots.dark_dots);
    EXPECT_NEAR(rows[2].time, 1.25, 1e-12);
    EXPECT_LE(max_strain_error(rows, step), 2e-4);
  }
}

// The threshold sits in the valley between the two grey levels (40 and 210).
TEST(Track, ValleyThresholdSeparatesThePhases) {
  const characterize::GreyImage img = test::dot_image({});
  const double t = characterize::valley_threshold(img, "synthetic");
  EXPECT_GT(t, 40.0 + 4 * 4.0);
  EXPECT_LT(t, 210.0 - 4 * 4.0);
}

// The CSV written by the command has the columns the issue names.
TEST(Track, WritesCsvWithFrameTimeDistanceStrain) {
  const fs::path d = temp_dir("csv");
  characterize::TrackOptions o;
  o.images = write_sequence(d, ".png", 3, 0.002, {});
  o.output = (d / "out.csv").string();
  o.plots_dir = (d / "plots").string();
  std::ostringstream log;
  ASSERT_EQ(characterize::run_track_tool(o, log), 0);
  const characterize::CsvTable t = characterize::read_csv(o.output);
  EXPECT_EQ(t.columns, (std::vector<std::string>{"frame", "time", "distance_px", "strain"}));
  EXPECT_EQ(t.rows(), 3u);
  EXPECT_NEAR(t.column("strain")[2], 0.004, 2e-4);
  EXPECT_TRUE(fs::exists(d / "plots" / "track_strain.svg"));
}

TEST(Track, ImagesWithoutTwoDotsNameTheFrame) {
  const fs::path d = temp_dir("bad");
  test::DotImageSpec one;
  one.x2 = -100.0;  // the second dot is outside the image
  test::DotImageSpec three;
  const std::string f0 = (d / "ok.png").string(), f1 = (d / "one_dot.png").string(), f2 = (d / "edge.png").string();
  characterize::write_grey_image(test::dot_image({}), f0);
  characterize::write_grey_image(test::dot_image(one), f1);
  test::DotImageSpec edge;
  edge.x2 = 510.0;  // cut by the border
  characterize::write_grey_image(test::dot_image(edge), f2);
  characterize::TrackOptions o;
  o.images = {f0, f1};
  try {
    characterize::track_images(o);
    ADD_FAILURE() << "no error";
  } catch (const characterize::DataError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("frame 1"), std::string::npos) << m;
    EXPECT_NE(m.find("one_dot.png"), std::string::npos) << m;
    EXPECT_NE(m.find("two needed"), std::string::npos) << m;
  }
  o.images = {f0, f2};
  try {
    characterize::track_images(o);
    ADD_FAILURE() << "no error";
  } catch (const characterize::DataError& e) {
    EXPECT_NE(std::string(e.what()).find("border"), std::string::npos) << e.what();
  }
  // A flat image has no bimodal histogram.
  characterize::GreyImage flat;
  flat.width = flat.height = 50;
  flat.v.assign(2500, 100.0f);
  EXPECT_THROW(characterize::detect_two_dots(flat, std::nullopt, "grey", "flat"), characterize::DataError);
  o.images = {(d / "missing.png").string()};
  EXPECT_THROW(characterize::track_images(o), characterize::DataError);
}

// Truncated and corrupt PNG and JPEG files: a DataError naming the file and the decoder's
// message (libpng crashed the tool on a truncated PNG; libjpeg read a truncated JPEG as an
// image with grey below the cut, which the tracker took for a picture of one dot).
TEST(Track, TruncatedAndCorruptImagesAreDecodingErrorsNamingTheFile) {
  const fs::path d = temp_dir("truncated");
  for (const std::string ext : {".png", ".jpg"}) {
    const auto files = write_sequence(d, ext, 3, 0.001, {});
    const auto size = fs::file_size(files[1]);
    fs::resize_file(files[1], size / 2);
    {
      std::ofstream(files[2], std::ios::binary | std::ios::in | std::ios::out).seekp(static_cast<std::streamoff>(fs::file_size(files[2]) / 3))
          << std::string(64, '\x5a');  // corrupt data in the middle
    }
    std::string what;
    try {
      (void)characterize::read_grey_image(files[1]);
    } catch (const characterize::DataError& e) {
      what = e.what();
    }
    EXPECT_NE(what.find(files[1]), std::string::npos) << ext << ": " << what;
    EXPECT_NE(what.find(ext == ".png" ? "PNG decoding error" : "JPEG decoding error"), std::string::npos) << what;
    // The sequence: every bad file named, frame by frame.
    characterize::TrackOptions o;
    o.images = files;
    o.images.push_back((d / ("empty" + ext)).string());
    std::ofstream(o.images.back()) << "";
    std::string all;
    try {
      (void)characterize::track_images(o);
    } catch (const characterize::DataError& e) {
      all = e.what();
    }
    EXPECT_NE(all.find("frame 1: " + files[1]), std::string::npos) << all;
    EXPECT_NE(all.find("frame 2: " + files[2]), std::string::npos) << all;
    EXPECT_NE(all.find("frame 3: " + o.images.back()), std::string::npos) << all;
    EXPECT_EQ(all.find("frame 0:"), std::string::npos) << all;
  }
}
