#pragma once
/// \file rheology_tool.hpp
/// Compatibility name for tests/verification: the tool is optimize/characterize/rheology_tool.hpp.
#include "optimize/characterize/rheology_tool.hpp"

namespace lamiflow::app {
using namespace lamiflow::characterize;
}  // namespace lamiflow::app
