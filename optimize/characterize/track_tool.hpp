#pragma once
/// \file track_tool.hpp
/// `lamiflow track`: the 2-point tracking strain measurement of seed Appendix A1. Per image:
/// binarize at the valley of the bimodal grey-level histogram (or a given threshold), fill the
/// holes inside the dots (Matlab imfill), take the centroids of the two dots (regionprops),
/// and report the axial strain from their distance, relative to the first image.
#include <optional>
#include <ostream>
#include <string>
#include <vector>

namespace lamiflow::characterize {

/// A grey-level image on the 8-bit scale 0..255 (16-bit images are scaled by 255/65535,
/// colour images converted with the Rec. 601 luma weights 0.299, 0.587, 0.114).
struct GreyImage {
  int width = 0, height = 0;
  std::vector<float> v;  ///< row-major, v[y * width + x]
  float at(int x, int y) const { return v[static_cast<std::size_t>(y) * width + x]; }
};

/// Reads a PNG, JPEG or TIFF file (by extension: .png, .jpg/.jpeg, .tif/.tiff): PNG with
/// libpng, JPEG with libjpeg (each with its error handler, so that a truncated or corrupt file
/// is a DataError naming the file and the decoder's message, never a crash; libjpeg's
/// warnings, such as a premature end of the file, count as errors), TIFF with VTK's reader.
/// Rows bottom-up (v row 0 = the file's last row), as VTK's readers store them. DataError
/// naming the file when it is missing or cannot be decoded.
GreyImage read_grey_image(const std::string& path);

/// Writes a PNG or TIFF (8 or 16 bits) or a JPEG (8 bits, quality 95); values clamped to
/// 0..255 (scaled to 0..65535 for 16 bits). std::runtime_error when writing fails.
void write_grey_image(const GreyImage& img, const std::string& path, int bits = 8);

/// The threshold at the valley of the bimodal grey-level histogram (256 bins): the histogram
/// is smoothed by a 3-point running mean until it has exactly two local maxima, and the
/// threshold is its minimum between them (Prewitt and Mendelsohn's minimum method; pixels
/// brighter than it are one phase). DataError naming `where` when no two maxima remain.
double valley_threshold(const GreyImage& img, const std::string& where);

struct Dot {
  double x = 0.0, y = 0.0;  ///< centroid, px (x to the right, y along the image rows)
  long area = 0;            ///< px, after hole filling
  long filled = 0;          ///< px added by hole filling
  double diameter = 0.0;    ///< equivalent diameter sqrt(4 area / pi), px
};

struct DotDetection {
  Dot first, second;        ///< ordered by x, then y
  double threshold = 0.0;   ///< grey level used
  bool dark_dots = false;   ///< dots darker than the background (the minority phase is the dots)
  int blobs = 0;            ///< connected regions above the speckle size
  double distance = 0.0;    ///< px
};

/// Finds the two dots: binarize (the minority phase is the dots), fill holes (background
/// regions not connected to the border), keep connected regions (8-neighbours) of at least
/// max(9 px, 2 % of the largest), require exactly two dominant ones (a third of at least half
/// the second's area is ambiguous), neither touching the border. Centroid "binary": the mean
/// pixel position of the filled region (the seed's regionprops); "grey" (default): weights
/// w = 1 inside the region farther than 3 px from its edge (holes included) and
/// w = clamp((I - background) / (dot - background), 0, 1) within 4 px of the edge, which
/// takes the blurred edge to sub-pixel accuracy. DataError naming `where` otherwise.
DotDetection detect_two_dots(const GreyImage& img, std::optional<double> threshold, const std::string& centroid,
                             const std::string& where);

struct TrackOptions {
  std::vector<std::string> images;   ///< in the order given
  std::optional<double> fps;         ///< frames per second (time = frame / fps)
  std::string times;                 ///< file with one time stamp (s) per image (alternative to fps)
  std::optional<double> threshold;   ///< grey level 0..255 (default: histogram valley per image)
  std::string centroid = "grey";     ///< grey | binary
  std::string output;                ///< CSV frame,time,distance_px,strain (required by the CLI)
  std::string plots_dir;             ///< if set: track_strain.svg
};

struct TrackRow {
  int frame = 0;
  double time = 0.0, distance = 0.0, strain = 0.0;
  DotDetection dots;
};

/// Runs the detection on every image; strain = d / d(first image) - 1.
std::vector<TrackRow> track_images(const TrackOptions& o);

/// The command: writes the CSV (and plot), prints a summary on `out`. Returns 0.
int run_track_tool(const TrackOptions& o, std::ostream& out);

}  // namespace lamiflow::characterize
