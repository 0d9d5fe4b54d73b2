#pragma once
/// \file orientation_tool.hpp
/// Compatibility name for tests/verification: the tool is optimize/characterize/orientation_tool.hpp.
#include "optimize/characterize/orientation_tool.hpp"

namespace lamiflow::app {
using namespace lamiflow::characterize;
}  // namespace lamiflow::app
