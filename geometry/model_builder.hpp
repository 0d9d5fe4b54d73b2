#pragma once
/// \file model_builder.hpp
/// Case -> model, including the gmsh geometry (charges, tray molds) that core cannot build.
#include "core/case.hpp"
#include "core/model.hpp"

namespace lamiflow::geometry {

/// Builds the model of a case: built-in meshes through core::build_model; mesh.type = "charge"
/// meshes the charges with gmsh, and tray.mold = "tray" adds the molds as tools lower_mold
/// (fixed) and upper_mold (press), with the press gaps from the tray when not given:
/// initial gap = lower flange level + stack thickness (the upper mold touches the charge),
/// final gap = tray.thickness.
ModelSpec make_model(const Case& c);

}  // namespace lamiflow::geometry
