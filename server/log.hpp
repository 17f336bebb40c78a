#pragma once
// One line per event on stderr, with an RFC 3339 UTC time stamp.

namespace grainflow::server {

[[gnu::format(printf, 1, 2)]] void log(const char* format, ...);

}  // namespace grainflow::server
