#pragma once
// Times as the store keeps them: milliseconds since the Unix epoch (UTC),
// and their RFC 3339 text for replies and logs. Here, at the bottom of the
// layers, so that api/ and server/ share one clock and one format.

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <ctime>
#include <string>

namespace grainflow::store {

inline std::int64_t now_ms() {
  using namespace std::chrono;
  return duration_cast<milliseconds>(system_clock::now().time_since_epoch()).count();
}

// "2026-12-15T17:22:02.123Z"
inline std::string rfc3339(std::int64_t ms_since_epoch) {
  const std::time_t secs = std::time_t(ms_since_epoch / 1000);
  std::tm tm{};
  gmtime_r(&secs, &tm);
  char buf[80];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday,
                tm.tm_hour, tm.tm_min, tm.tm_sec, int(ms_since_epoch % 1000));
  return buf;
}

}  // namespace grainflow::store
