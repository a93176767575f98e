// The bar chart of swba_stress: drift per playback variant, one panel per clip, one bar per
// window mode, the value written above each bar ("n/a" where drift was not measured).
// Drawn with firmware_like/report/svg_writer.hpp.
#pragma once

#include <string>
#include <vector>

#include "common/status.hpp"
#include "stress_matrix.hpp"

namespace swba::stress {

Status WriteDriftChart(const char* path, const std::vector<std::string>& clips,
                       const std::vector<Variant>& variants, const std::vector<std::string>& modes,
                       const std::vector<RunResult>& runs);

}  // namespace swba::stress
