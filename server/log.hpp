#pragma once
// One line per event on stderr, with an RFC 3339 UTC time stamp. Control
// characters and backslashes in the line are escaped (\n, \xNN, \\), so
// that what a client sent (a path with %0A) cannot forge or split a line.

#include <string>
#include <string_view>

namespace grainflow::server {

[[gnu::format(printf, 1, 2)]] void log(const char* format, ...);

std::string escape_for_log(std::string_view);

}  // namespace grainflow::server
