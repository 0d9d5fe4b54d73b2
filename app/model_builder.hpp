#pragma once
/// \file model_builder.hpp
/// Compatibility name for tests/verification: the model builder is geometry/model_builder.hpp.
#include "geometry/model_builder.hpp"

namespace lamiflow::app {
using geometry::make_model;
}  // namespace lamiflow::app
