#pragma once
/// \file images.hpp
/// Offscreen PNG images of a run (VTK through OSMesa, reports/offscreen_gl.hpp): deformation
/// snapshots (seed Fig. 10), fibre orientation glyphs (Fig. 11), stress maps with black glyphs
/// (Fig. 12), thickness, contact, fill and WFT shear-angle maps. reports/README.md "Results, images and
/// the report" describes every view.
#include <limits>
#include <memory>
#include <string>

#include "reports/metrics.hpp"

namespace lamiflow::reports {

struct ImageOptions {
  int width = 1000, height = 700;   ///< pixels
  /// y of the xz section plane of the deformation snapshots (the part y >= cut_y is shown);
  /// NaN: a y-symmetry plane of the model if there is one (the model is already the half),
  /// else the centre of the charge.
  double cut_y = std::numeric_limits<double>::quiet_NaN();
  int fibre_layer = -1;             ///< layer of the fibre and stress views; -1: the topmost suspension layer
  std::size_t max_glyphs = 40000;   ///< at most this many fibre glyphs (one per bin of the view plane)
};

/// Draws the images of one run; holds the render window and the mesh structure between calls.
class ImageRenderer {
 public:
  /// `first` and `last` are the run's first and last frames: the deformation camera is fixed
  /// on their union (with the lower mold) so that every snapshot has the same view.
  ImageRenderer(const RunContext& c, const ImageOptions& o, const FrameData& first, const FrameData& last);
  ~ImageRenderer();
  ImageRenderer(const ImageRenderer&) = delete;
  ImageRenderer& operator=(const ImageRenderer&) = delete;

  /// False when offscreen OpenGL is not available (why_not() says why); no image is drawn then.
  bool available() const;
  const std::string& why_not() const;
  /// Layer of the fibre and stress views (-1 when the charge has no suspension layer).
  int fibre_layer() const;

  /// Half model cut through the xz-plane, upper mold hidden, layers coloured (seed Fig. 10).
  void deformation(const FrameData& f, const std::string& title, const std::string& png);
  /// Fibre glyphs of the fibre layer, top view: rainbow by lambda1 (seed Fig. 11).
  void fibre(const FrameData& f, const FrameMetrics& m, const std::string& title, const std::string& png);
  /// Stress component (0 xx, 1 yy, 3 xy) of the fibre layer with black glyphs (seed Fig. 12).
  void stress(const FrameData& f, const FrameMetrics& m, int component, const std::string& title, const std::string& png);
  /// Formed thickness on the top skin.
  void thickness(const FrameData& f, const FrameMetrics& m, const std::string& title, const std::string& png);
  /// Contact pressure on the bottom skin (seen from above).
  void contact(const FrameData& f, const std::string& title, const std::string& png);
  /// Lower mold coloured by the covered share of each triangle.
  void fill(const FrameData& f, const FillResult& fill, const std::string& title, const std::string& png);
  /// A per-element value (M, NaN where not defined) on the top of the fibre layer with its
  /// fibre glyphs, colour from its minimum to its maximum (the local stiffness maps).
  void element_map(const FrameData& f, const FrameMetrics& m, const std::vector<double>& values, const std::string& unit,
                   const std::string& title, const std::string& png);
  /// A value on the top skin of the formed part, seen from above: per node (N values) or per
  /// element (M values, each skin face showing its element's), colour from 0 (or the
  /// minimum, if negative) to the maximum, or to the 99th percentile of |value| when
  /// `clip99` (stress concentrations at supports). The structural load case's maps.
  void skin_map(const FrameData& f, const std::vector<double>& values, bool clip99, const std::string& unit,
                const std::string& title, const std::string& png);
  /// WFT in-plane shear angle on the top of the woven layer; above the locking angle in magenta.
  void shear(const FrameData& f, const FrameMetrics& m, double locking_angle, const std::string& title,
             const std::string& png);

 private:
  struct Impl;
  std::unique_ptr<Impl> m_impl;
};

}  // namespace lamiflow::reports
