#include "server/log.hpp"

#include "api/jobs.hpp"

#include <cstdarg>
#include <cstdio>
#include <mutex>

namespace grainflow::server {

void log(const char* format, ...) {
  static std::mutex mutex;
  char line[2048];
  va_list args;
  va_start(args, format);
  std::vsnprintf(line, sizeof line, format, args);
  va_end(args);
  const std::string stamp = api::rfc3339(api::now_ms());
  std::lock_guard lock(mutex);
  std::fprintf(stderr, "%s %s\n", stamp.c_str(), line);
}

}  // namespace grainflow::server
