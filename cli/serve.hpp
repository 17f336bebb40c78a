#pragma once
// grainflow serve: the HTTP service.

#include <string>
#include <vector>

namespace grainflow::cli {

int serve_command(const std::vector<std::string>& args);

}  // namespace grainflow::cli
