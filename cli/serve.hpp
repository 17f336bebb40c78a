#pragma once
// grainflow serve: the HTTP service (and its workers); grainflow worker: workers only.

#include <string>
#include <vector>

namespace grainflow::cli {

int serve_command(const std::vector<std::string>& args);
// grainflow worker: runs jobs of a shared database, no HTTP.
int worker_command(const std::vector<std::string>& args);

}  // namespace grainflow::cli
