#include "optimize/characterize/track_tool.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>

#include <csetjmp>
#include <cstdio>
#include <memory>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <jpeglib.h>
#include <png.h>
#include <vtkDataArray.h>
#include <vtkImageData.h>
#include <vtkImageReader2.h>
#include <vtkImageWriter.h>
#include <vtkJPEGWriter.h>
#include <vtkNew.h>
#include <vtkPNGWriter.h>
#include <vtkPointData.h>
#include <vtkSmartPointer.h>
#include <vtkTIFFReader.h>
#include <vtkTIFFWriter.h>

#include "optimize/characterize/csv_table.hpp"
#include "reports/svg_plot.hpp"

namespace lamiflow::characterize {

using reports::Plot;
using reports::PlotSeries;

namespace fs = std::filesystem;

namespace {

std::string extension(const std::string& path) {
  std::string e = fs::path(path).extension().string();
  for (char& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

// Grey level of pixel `p` with `nc` channels (1: grey, 3: RGB), as VTK's readers gave it
// before: 0.299 R + 0.587 G + 0.114 B.
template <class T>
float grey_of(const T* p, int nc, double scale) {
  const double v = nc >= 3 ? 0.299 * p[0] + 0.587 * p[1] + 0.114 * p[2] : static_cast<double>(p[0]);
  return static_cast<float>(v * scale);
}

using File = std::unique_ptr<std::FILE, int (*)(std::FILE*)>;
File open_image(const std::string& path) {
  File f(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!f) throw DataError(fmt::format("{}: cannot open the image", path));
  return f;
}

// libpng reports errors through png_error: the handler keeps the message and jumps back to
// the setjmp of the reader (libpng's documented error handling), which then throws.
struct PngError {
  std::string message;
};
void png_on_error(png_structp png, png_const_charp message) {
  static_cast<PngError*>(png_get_error_ptr(png))->message = message;
  png_longjmp(png, 1);
}
void png_on_warning(png_structp, png_const_charp) {}

// PNG with libpng: palette and low bit depths expanded, alpha dropped, 16 bits kept (scaled
// to 0..255). Rows bottom-up, as VTK's readers stored them (row 0 = the file's last row).
GreyImage read_png(const std::string& path) {
  File f = open_image(path);
  png_byte sig[8] = {};
  if (std::fread(sig, 1, 8, f.get()) != 8 || png_sig_cmp(sig, 0, 8) != 0)
    throw DataError(fmt::format("{}: not a PNG file", path));
  PngError err;
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &err, png_on_error, png_on_warning);
  if (!png) throw DataError(fmt::format("{}: cannot start the PNG decoder", path));
  png_infop info = png_create_info_struct(png);
  GreyImage g;
  std::vector<png_byte> buffer;
  std::vector<png_bytep> rows;
  png_uint_32 w = 0, h = 0;
  int depth = 0, channels = 0;
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, info ? &info : nullptr, nullptr);
    throw DataError(fmt::format("{}: PNG decoding error: {}", path, err.message));
  }
  if (!info) png_error(png, "out of memory");
  png_init_io(png, f.get());
  png_set_sig_bytes(png, 8);
  png_read_info(png, info);
  png_set_expand(png);
  png_set_strip_alpha(png);
  png_set_swap(png);  // 16-bit samples in the host's byte order
  png_read_update_info(png, info);
  w = png_get_image_width(png, info);
  h = png_get_image_height(png, info);
  depth = png_get_bit_depth(png, info);
  channels = png_get_channels(png, info);
  if (w < 1 || h < 1 || w > 100000 || h > 100000) png_error(png, "image size out of range");
  const std::size_t row_bytes = png_get_rowbytes(png, info);
  buffer.resize(row_bytes * h);
  rows.resize(h);
  for (png_uint_32 y = 0; y < h; ++y) rows[y] = buffer.data() + row_bytes * y;
  png_read_image(png, rows.data());
  png_read_end(png, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);
  g.width = static_cast<int>(w);
  g.height = static_cast<int>(h);
  g.v.resize(static_cast<std::size_t>(w) * h);
  for (png_uint_32 y = 0; y < h; ++y) {
    const png_bytep row = rows[h - 1 - y];
    for (png_uint_32 x = 0; x < w; ++x) {
      float& out = g.v[static_cast<std::size_t>(y) * w + x];
      if (depth == 16) out = grey_of(reinterpret_cast<const std::uint16_t*>(row) + x * channels, channels, 255.0 / 65535.0);
      else out = grey_of(row + x * channels, channels, 1.0);
    }
  }
  return g;
}

// libjpeg: errors and warnings alike (a truncated file is only a warning to libjpeg, which
// then fills the rest of the image with grey) jump back to the reader, which throws.
struct JpegError {
  jpeg_error_mgr mgr;
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX];
};
void jpeg_on_error(j_common_ptr c) {
  JpegError* e = reinterpret_cast<JpegError*>(c->err);
  (*c->err->format_message)(c, e->message);
  std::longjmp(e->jump, 1);
}
void jpeg_on_message(j_common_ptr c, int level) {
  if (level < 0) jpeg_on_error(c);  // a warning: corrupt data
}

GreyImage read_jpeg(const std::string& path) {
  File f = open_image(path);
  jpeg_decompress_struct cinfo{};
  JpegError err{};
  cinfo.err = jpeg_std_error(&err.mgr);
  err.mgr.error_exit = jpeg_on_error;
  err.mgr.emit_message = jpeg_on_message;
  GreyImage g;
  std::vector<JSAMPLE> buffer;
  if (setjmp(err.jump)) {
    jpeg_destroy_decompress(&cinfo);
    throw DataError(fmt::format("{}: JPEG decoding error: {}", path, err.message));
  }
  jpeg_create_decompress(&cinfo);
  jpeg_stdio_src(&cinfo, f.get());
  jpeg_read_header(&cinfo, TRUE);
  jpeg_start_decompress(&cinfo);
  const JDIMENSION w = cinfo.output_width, h = cinfo.output_height;
  const int channels = cinfo.output_components;
  buffer.resize(static_cast<std::size_t>(w) * h * channels);
  while (cinfo.output_scanline < h) {
    JSAMPROW row = buffer.data() + static_cast<std::size_t>(cinfo.output_scanline) * w * channels;
    jpeg_read_scanlines(&cinfo, &row, 1);
  }
  jpeg_finish_decompress(&cinfo);
  jpeg_destroy_decompress(&cinfo);
  g.width = static_cast<int>(w);
  g.height = static_cast<int>(h);
  g.v.resize(static_cast<std::size_t>(w) * h);
  for (JDIMENSION y = 0; y < h; ++y)
    for (JDIMENSION x = 0; x < w; ++x)
      g.v[static_cast<std::size_t>(y) * w + x] =
          grey_of(buffer.data() + (static_cast<std::size_t>(h - 1 - y) * w + x) * channels, channels, 1.0);
  return g;
}

}  // namespace

GreyImage read_grey_image(const std::string& path) {
  if (!fs::is_regular_file(path)) throw DataError(fmt::format("{}: image file not found", path));
  const std::string e = extension(path);
  if (e == ".png") return read_png(path);
  if (e == ".jpg" || e == ".jpeg") return read_jpeg(path);
  vtkSmartPointer<vtkImageReader2> r;
  if (e == ".tif" || e == ".tiff") r = vtkSmartPointer<vtkTIFFReader>::New();
  else throw DataError(fmt::format("{}: unsupported image type '{}' (PNG, JPEG or TIFF)", path, e));
  if (!r->CanReadFile(path.c_str()))
    throw DataError(fmt::format("{}: not a readable {} image", path, e.substr(1)));
  r->SetFileName(path.c_str());
  r->Update();
  vtkImageData* im = r->GetOutput();
  vtkDataArray* a = im ? im->GetPointData()->GetScalars() : nullptr;
  int dims[3] = {0, 0, 0};
  if (im) im->GetDimensions(dims);
  if (!a || dims[0] < 1 || dims[1] < 1)
    throw DataError(fmt::format("{}: the {} reader returned no pixels", path, e.substr(1)));
  GreyImage g;
  g.width = dims[0];
  g.height = dims[1];
  const int nc = a->GetNumberOfComponents();
  double scale = 1.0;
  switch (a->GetDataType()) {
    case VTK_UNSIGNED_CHAR: scale = 1.0; break;
    case VTK_UNSIGNED_SHORT: scale = 255.0 / 65535.0; break;
    case VTK_FLOAT:
    case VTK_DOUBLE: {
      double range[2];
      a->GetRange(range, 0);
      scale = range[1] <= 1.0 ? 255.0 : 1.0;
      break;
    }
    default: scale = 1.0;
  }
  const std::size_t n = static_cast<std::size_t>(g.width) * static_cast<std::size_t>(g.height);
  g.v.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const vtkIdType id = static_cast<vtkIdType>(i);
    const double val = nc >= 3 ? 0.299 * a->GetComponent(id, 0) + 0.587 * a->GetComponent(id, 1) +
                                     0.114 * a->GetComponent(id, 2)
                               : a->GetComponent(id, 0);
    g.v[i] = static_cast<float>(val * scale);
  }
  return g;
}

void write_grey_image(const GreyImage& img, const std::string& path, int bits) {
  const std::string e = extension(path);
  const bool jpeg = e == ".jpg" || e == ".jpeg";
  if (bits != 8 && bits != 16) throw std::invalid_argument(fmt::format("write_grey_image: bits = {} (8 or 16)", bits));
  if (jpeg && bits != 8) throw std::invalid_argument("write_grey_image: JPEG is 8 bits");
  vtkNew<vtkImageData> im;
  im->SetDimensions(img.width, img.height, 1);
  im->AllocateScalars(bits == 8 ? VTK_UNSIGNED_CHAR : VTK_UNSIGNED_SHORT, 1);
  const std::size_t n = img.v.size();
  if (bits == 8) {
    auto* p = static_cast<unsigned char*>(im->GetScalarPointer());
    for (std::size_t i = 0; i < n; ++i) p[i] = static_cast<unsigned char>(std::clamp(std::lround(img.v[i]), 0L, 255L));
  } else {
    auto* p = static_cast<unsigned short*>(im->GetScalarPointer());
    for (std::size_t i = 0; i < n; ++i)
      p[i] = static_cast<unsigned short>(std::clamp(std::lround(img.v[i] * 65535.0 / 255.0), 0L, 65535L));
  }
  vtkSmartPointer<vtkImageWriter> w;
  if (e == ".png") w = vtkSmartPointer<vtkPNGWriter>::New();
  else if (e == ".tif" || e == ".tiff") w = vtkSmartPointer<vtkTIFFWriter>::New();
  else if (jpeg) {
    auto j = vtkSmartPointer<vtkJPEGWriter>::New();
    j->SetQuality(95);
    w = j;
  } else {
    throw std::invalid_argument(fmt::format("{}: unsupported image type '{}' (PNG, JPEG or TIFF)", path, e));
  }
  w->SetFileName(path.c_str());
  w->SetInputData(im);
  w->Write();
  if (w->GetErrorCode() != 0 || !fs::is_regular_file(path))
    throw std::runtime_error(fmt::format("{}: writing the image failed", path));
}

double valley_threshold(const GreyImage& img, const std::string& where) {
  std::array<double, 256> h{};
  for (const float v : img.v) h[static_cast<std::size_t>(std::clamp(std::lround(v), 0L, 255L))] += 1.0;
  const auto maxima = [](const std::array<double, 256>& y, int& first, int& second) {
    int n = 0;
    for (int k = 1; k < 255; ++k)
      if (y[k - 1] < y[k] && y[k + 1] < y[k]) {
        if (n == 0) first = k;
        else if (n == 1) second = k;
        ++n;
      }
    return n;
  };
  int first = -1, second = -1;
  for (int iter = 0; iter < 10000; ++iter) {
    if (maxima(h, first, second) == 2) {
      int best = first;
      for (int k = first; k <= second; ++k)
        if (h[k] < h[best]) best = k;
      // The middle of a flat minimum (an empty stretch between well-separated phases).
      int end = best;
      while (end + 1 <= second && h[end + 1] == h[best]) ++end;
      return 0.5 * (best + end);
    }
    std::array<double, 256> s{};
    s[0] = (h[0] + h[1]) / 3.0;
    s[255] = (h[254] + h[255]) / 3.0;
    for (int k = 1; k < 255; ++k) s[k] = (h[k - 1] + h[k] + h[k + 1]) / 3.0;
    h = s;
  }
  throw DataError(fmt::format("{}: the grey-level histogram is not bimodal (no two maxima after 10000 smoothing "
                              "passes): give --threshold",
                              where));
}

namespace {

/// Connected regions of a mask (8-neighbours), each as pixel indices.
std::vector<std::vector<std::size_t>> regions(const std::vector<char>& m, int w, int h) {
  std::vector<int> label(m.size(), -1);
  std::vector<std::vector<std::size_t>> out;
  std::vector<std::size_t> stack;
  for (std::size_t s = 0; s < m.size(); ++s) {
    if (!m[s] || label[s] >= 0) continue;
    const int id = static_cast<int>(out.size());
    out.emplace_back();
    label[s] = id;
    stack.push_back(s);
    while (!stack.empty()) {
      const std::size_t p = stack.back();
      stack.pop_back();
      out[id].push_back(p);
      const int x = static_cast<int>(p % w), y = static_cast<int>(p / w);
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int X = x + dx, Y = y + dy;
          if (X < 0 || Y < 0 || X >= w || Y >= h) continue;
          const std::size_t q = static_cast<std::size_t>(Y) * w + X;
          if (m[q] && label[q] < 0) {
            label[q] = id;
            stack.push_back(q);
          }
        }
    }
  }
  return out;
}

/// imfill 'holes': background pixels not 4-connected to the border become foreground.
/// Returns the number of pixels filled.
long fill_holes(std::vector<char>& m, int w, int h) {
  std::vector<char> outside(m.size(), 0);
  std::vector<std::size_t> stack;
  const auto seed = [&](int x, int y) {
    const std::size_t p = static_cast<std::size_t>(y) * w + x;
    if (!m[p] && !outside[p]) {
      outside[p] = 1;
      stack.push_back(p);
    }
  };
  for (int x = 0; x < w; ++x) seed(x, 0), seed(x, h - 1);
  for (int y = 0; y < h; ++y) seed(0, y), seed(w - 1, y);
  while (!stack.empty()) {
    const std::size_t p = stack.back();
    stack.pop_back();
    const int x = static_cast<int>(p % w), y = static_cast<int>(p / w);
    if (x > 0) seed(x - 1, y);
    if (x + 1 < w) seed(x + 1, y);
    if (y > 0) seed(x, y - 1);
    if (y + 1 < h) seed(x, y + 1);
  }
  long filled = 0;
  for (std::size_t p = 0; p < m.size(); ++p)
    if (!m[p] && !outside[p]) m[p] = 1, ++filled;
  return filled;
}

double median_of(std::vector<float> v) {
  if (v.empty()) return 0.0;
  const auto mid = v.begin() + static_cast<long>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

}  // namespace

DotDetection detect_two_dots(const GreyImage& img, std::optional<double> threshold, const std::string& centroid,
                             const std::string& where) {
  if (centroid != "grey" && centroid != "binary")
    throw std::invalid_argument(fmt::format("--centroid \"{}\": one of grey, binary", centroid));
  const int w = img.width, h = img.height;
  if (w < 3 || h < 3) throw DataError(fmt::format("{}: image of {} x {} px is too small", where, w, h));
  DotDetection d;
  d.threshold = threshold ? *threshold : valley_threshold(img, where);
  std::vector<char> m(img.v.size());
  long n_bright = 0;
  for (std::size_t p = 0; p < m.size(); ++p) n_bright += img.v[p] > d.threshold;
  // The dots are the minority phase: white dots on a black specimen in the seed (Fig. 5).
  d.dark_dots = 2 * n_bright > static_cast<long>(m.size());
  for (std::size_t p = 0; p < m.size(); ++p) m[p] = d.dark_dots ? img.v[p] <= d.threshold : img.v[p] > d.threshold;
  const std::vector<char> raw = m;
  fill_holes(m, w, h);
  std::vector<std::vector<std::size_t>> reg = regions(m, w, h);
  std::sort(reg.begin(), reg.end(), [](const auto& a, const auto& b) { return a.size() > b.size(); });
  const std::size_t min_area = reg.empty() ? 9 : std::max<std::size_t>(9, reg[0].size() / 50);
  while (!reg.empty() && reg.back().size() < min_area) reg.pop_back();
  d.blobs = static_cast<int>(reg.size());
  const char* phase = d.dark_dots ? "dark" : "bright";
  if (reg.size() < 2)
    throw DataError(fmt::format("{}: found {} dot(s) ({} regions of >= {} px after binarizing at grey level {:.1f}), "
                                "two needed",
                                where, reg.size(), phase, min_area, d.threshold));
  if (reg.size() > 2 && 2 * reg[2].size() >= reg[1].size())
    throw DataError(fmt::format("{}: {} {} regions of similar size ({}, {}, {} px, grey level {:.1f}): cannot tell "
                                "the two dots apart",
                                where, reg.size(), phase, reg[0].size(), reg[1].size(), reg[2].size(), d.threshold));
  // Levels for the grey-weighted centroid: the background (outside every region) and the dots.
  std::vector<float> bgv, fgv;
  for (std::size_t p = 0; p < m.size(); ++p)
    if (!m[p]) bgv.push_back(img.v[p]);
  Dot dots[2];
  std::vector<int> owner(m.size(), -1);  // which dot a pixel is nearer to (for the edge bands)
  for (int k = 0; k < 2; ++k) {
    const auto& R = reg[k];
    long filled = 0;
    double sx = 0.0, sy = 0.0;
    for (const std::size_t p : R) {
      const int x = static_cast<int>(p % w), y = static_cast<int>(p / w);
      if (x == 0 || y == 0 || x == w - 1 || y == h - 1)
        throw DataError(fmt::format("{}: a dot touches the image border at pixel ({}, {}); its centroid would be "
                                    "wrong",
                                    where, x, y));
      filled += !raw[p];
      sx += x;
      sy += y;
      if (raw[p]) fgv.push_back(img.v[p]);
    }
    dots[k].area = static_cast<long>(R.size());
    dots[k].filled = filled;
    dots[k].diameter = std::sqrt(4.0 * static_cast<double>(R.size()) / std::numbers::pi);
    dots[k].x = sx / static_cast<double>(R.size());
    dots[k].y = sy / static_cast<double>(R.size());
  }
  if (centroid == "grey") {
    const double bg = median_of(bgv), fg = median_of(fgv);
    if (std::abs(fg - bg) < 1.0)
      throw DataError(fmt::format("{}: dots and background have the same grey level ({:.1f})", where, fg));
    // Grey-level weight 0 (background) .. 1 (dot), with a dead zone of two noise sigmas at
    // both ends so that background and dot pixels carry no noise into the centroid. Any
    // monotonic weight of a round dot's grey level is rotationally symmetric about its centre,
    // so the dead zone moves no centroid; it only removes noise.
    std::vector<float> dev;
    for (const float v : bgv) dev.push_back(std::abs(v - static_cast<float>(bg)));
    const double noise = 1.4826 * median_of(dev);  // robust sigma of the background
    const double dz = std::min(2.0 * noise, 0.25 * std::abs(fg - bg)) * (fg > bg ? 1.0 : -1.0);
    const auto weight = [&](std::size_t p) {
      return std::clamp((img.v[p] - bg - dz) / (fg - bg - 2.0 * dz), 0.0, 1.0);
    };
    for (int k = 0; k < 2; ++k) {
      const auto& R = reg[k];
      // The band around the region's edge must hold the whole blurred edge. Its half width
      // follows from the transition width t_out measured outside the region (pixels above
      // 5 % of the contrast, per unit of perimeter; about 1.6 sigma for a Gaussian blur and a
      // threshold near the middle): band = ceil(1.8 t_out + 1) px, about 3 sigma + 1, between
      // 3 px and a quarter diameter. Outside only, because holes inside the dot have edges of
      // their own. In the band the grey level weights the pixel; farther inside the weight is
      // 1 (holes included, as imfill): a band narrower than the blur would clip the edge
      // profile where the binary edge happens to fall and bias the centroid.
      const int r_max = std::max(3, static_cast<int>(dots[k].diameter / 4.0));
      int x0 = w, x1 = -1, y0 = h, y1 = -1;
      for (const std::size_t p : R) {
        const int x = static_cast<int>(p % w), y = static_cast<int>(p / w);
        x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
      }
      const int bx0 = std::max(0, x0 - r_max), bx1 = std::min(w - 1, x1 + r_max);
      const int by0 = std::max(0, y0 - r_max), by1 = std::min(h - 1, y1 + r_max);
      const int bw = bx1 - bx0 + 1, bh = by1 - by0 + 1;
      std::vector<char> mine(static_cast<std::size_t>(bw) * bh, 0);
      for (const std::size_t p : R) {
        const int x = static_cast<int>(p % w), y = static_cast<int>(p / w);
        mine[static_cast<std::size_t>(y - by0) * bw + (x - bx0)] = 1;
      }
      // Distance (px, capped at r_max + 1) from each pixel of the box to the other phase.
      std::vector<std::pair<int, int>> offs;
      for (int dy = -r_max; dy <= r_max; ++dy)
        for (int dx = -r_max; dx <= r_max; ++dx)
          if (dx * dx + dy * dy <= r_max * r_max) offs.emplace_back(dx, dy);
      std::sort(offs.begin(), offs.end(), [](const auto& a, const auto& b) {
        return a.first * a.first + a.second * a.second < b.first * b.first + b.second * b.second;
      });
      std::vector<double> dist(mine.size(), r_max + 1.0);
      for (int y = 0; y < bh; ++y)
        for (int x = 0; x < bw; ++x) {
          const char me = mine[static_cast<std::size_t>(y) * bw + x];
          for (const auto& [dx, dy] : offs) {
            const int X = x + dx, Y = y + dy;
            const char other = (X >= 0 && Y >= 0 && X < bw && Y < bh) ? mine[static_cast<std::size_t>(Y) * bw + X] : 0;
            if (other != me) {
              dist[static_cast<std::size_t>(y) * bw + x] = std::sqrt(double(dx * dx + dy * dy));
              break;
            }
          }
        }
      const auto img_index = [&](int x, int y) { return static_cast<std::size_t>(y + by0) * w + (x + bx0); };
      long n_out = 0;
      for (int y = 0; y < bh; ++y)
        for (int x = 0; x < bw; ++x) {
          const std::size_t q = static_cast<std::size_t>(y) * bw + x;
          n_out += !mine[q] && dist[q] <= r_max && (img.v[img_index(x, y)] - bg) / (fg - bg) > 0.05;
        }
      const double perimeter = 2.0 * std::sqrt(std::numbers::pi * static_cast<double>(R.size()));
      const int band =
          std::clamp(static_cast<int>(std::ceil(1.8 * static_cast<double>(n_out) / perimeter + 1.0)), 3, r_max);
      double sw = 0.0, sx = 0.0, sy = 0.0;
      for (int y = 0; y < bh; ++y)
        for (int x = 0; x < bw; ++x) {
          const std::size_t q = static_cast<std::size_t>(y) * bw + x;
          const std::size_t p = img_index(x, y);
          const bool inside = mine[q] != 0;
          if (!inside && dist[q] > band) continue;
          if (!inside && owner[p] >= 0 && owner[p] != k) continue;  // the other dot's band
          owner[p] = k;
          const double wt = inside && dist[q] > band ? 1.0 : weight(p);
          sw += wt;
          sx += wt * (x + bx0);
          sy += wt * (y + by0);
        }
      dots[k].x = sx / sw;
      dots[k].y = sy / sw;
    }
  }
  if (std::make_pair(dots[1].x, dots[1].y) < std::make_pair(dots[0].x, dots[0].y)) std::swap(dots[0], dots[1]);
  d.first = dots[0];
  d.second = dots[1];
  d.distance = std::hypot(d.second.x - d.first.x, d.second.y - d.first.y);
  return d;
}

namespace {

std::vector<double> read_times(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw DataError(fmt::format("{}: cannot open the time-stamp file", path));
  std::vector<double> t;
  std::string line;
  long ln = 0;
  while (std::getline(in, line)) {
    ++ln;
    const auto c = line.find_first_of(",;");
    std::string f = line.substr(0, c);
    f.erase(0, f.find_first_not_of(" \t\r"));
    f.erase(f.find_last_not_of(" \t\r") + 1);
    if (f.empty() || f[0] == '#') continue;
    try {
      std::size_t used = 0;
      const double v = std::stod(f, &used);
      if (used != f.size()) throw std::invalid_argument(f);
      t.push_back(v);
    } catch (const std::exception&) {
      if (t.empty() && ln == 1) continue;  // a header line such as "time"
      throw DataError(fmt::format("{}, line {}: '{}' is not a time stamp (s)", path, ln, f));
    }
  }
  return t;
}

}  // namespace

std::vector<TrackRow> track_images(const TrackOptions& o) {
  if (o.images.empty()) throw std::invalid_argument("track: no images given");
  if (o.fps && !o.times.empty()) throw std::invalid_argument("track: give --fps or --times, not both");
  if (o.fps && !(*o.fps > 0.0)) throw std::invalid_argument(fmt::format("--fps = {} must be > 0", *o.fps));
  std::vector<double> times;
  if (!o.times.empty()) {
    times = read_times(o.times);
    if (times.size() != o.images.size())
      throw DataError(fmt::format("{}: {} time stamps for {} images", o.times, times.size(), o.images.size()));
    for (std::size_t i = 1; i < times.size(); ++i)
      if (!(times[i] > times[i - 1]))
        throw DataError(fmt::format("{}: time stamp {} ({} s) does not increase", o.times, i + 1, times[i]));
  }
  const double fps = o.fps.value_or(1.0);
  std::vector<TrackRow> rows;
  std::vector<std::string> decode_errors;
  for (std::size_t i = 0; i < o.images.size(); ++i) {
    const std::string where = fmt::format("frame {} ({})", i, o.images[i]);
    GreyImage img;
    try {
      img = read_grey_image(o.images[i]);
    } catch (const DataError& e) {
      // Every file is decoded, so that one run names every bad file.
      decode_errors.push_back(fmt::format("frame {}: {}", i, e.what()));
      continue;
    }
    if (!decode_errors.empty()) continue;  // no tracking against a frame 0 or sequence with holes
    TrackRow r;
    r.frame = static_cast<int>(i);
    r.time = times.empty() ? static_cast<double>(i) / fps : times[i];
    r.dots = detect_two_dots(img, o.threshold, o.centroid, where);
    r.distance = r.dots.distance;
    if (!rows.empty()) {
      // The same two dots: their sizes must not jump (a lost or a merged dot).
      const Dot& a = rows.front().dots.first;
      const Dot& b = r.dots.first;
      if (std::abs(static_cast<double>(b.area - a.area)) > 0.5 * static_cast<double>(a.area))
        throw DataError(fmt::format("{}: dot area {} px against {} px in frame 0: not the same dots", where, b.area,
                                    a.area));
    }
    r.strain = rows.empty() ? 0.0 : r.distance / rows.front().distance - 1.0;
    rows.push_back(r);
  }
  if (!decode_errors.empty())
    throw DataError(fmt::format("{} of {} images cannot be decoded:\n  {}", decode_errors.size(), o.images.size(),
                                fmt::join(decode_errors, "\n  ")));
  return rows;
}

int run_track_tool(const TrackOptions& o, std::ostream& out) {
  if (o.output.empty()) throw std::invalid_argument("track: -o OUT.csv is required");
  const std::vector<TrackRow> rows = track_images(o);
  {
    std::ofstream f(o.output);
    if (!f) throw std::runtime_error(fmt::format("{}: cannot write", o.output));
    f << "frame,time,distance_px,strain\n";
    for (const auto& r : rows) f << fmt::format("{},{:.9g},{:.6f},{:.8e}\n", r.frame, r.time, r.distance, r.strain);
  }
  if (!o.plots_dir.empty()) {
    fs::create_directories(o.plots_dir);
    Plot p{"2-point tracking: axial strain (seed Appendix A1)", "time (s)", "strain (-)", {}, {}};
    PlotSeries s{"strain", {}, {}};
    s.markers = true;
    for (const auto& r : rows) s.x.push_back(r.time), s.y.push_back(r.strain);
    p.series.push_back(s);
    write_plot(p, (fs::path(o.plots_dir) / "track_strain.svg").string());
  }
  const auto& f0 = rows.front().dots;
  double smin = 0.0, smax = 0.0;
  long filled = 0;
  for (const auto& r : rows) {
    smin = std::min(smin, r.strain), smax = std::max(smax, r.strain);
    filled += r.dots.first.filled + r.dots.second.filled;
  }
  out << fmt::format("2-point tracking: {} images, {} centroid, threshold {} (frame 0: grey level {:.1f}, {} dots)\n",
                     rows.size(), o.centroid, o.threshold ? "given" : "at the histogram valley", f0.threshold,
                     f0.dark_dots ? "dark" : "bright");
  out << fmt::format("frame 0: dots of {:.1f} and {:.1f} px diameter, {:.3f} px apart; {} hole pixels filled over all "
                     "frames\n",
                     f0.first.diameter, f0.second.diameter, f0.distance, filled);
  out << fmt::format("strain from {:.6g} to {:.6g}; time from {:g} to {:g} s{}\n", smin, smax, rows.front().time,
                     rows.back().time, o.fps || !o.times.empty() ? "" : " (no --fps or --times: 1 frame per second)");
  out << fmt::format("written: {}{}\n", o.output,
                     o.plots_dir.empty() ? "" : fmt::format(", {}/track_strain.svg", o.plots_dir));
  return 0;
}

}  // namespace lamiflow::characterize
