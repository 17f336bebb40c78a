#include "server/log.hpp"

#include "store/clock.hpp"

#include <cstdarg>
#include <cstdio>
#include <mutex>

namespace grainflow::server {

std::string escape_for_log(std::string_view s) {
  std::string out;
  out.reserve(s.size());
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (c == '\\') out += "\\\\";
    else if (c == '\n') out += "\\n";
    else if (c == '\r') out += "\\r";
    else if (c == '\t') out += "\\t";
    else if (c < 0x20 || c == 0x7f) {
      char hex[5];
      std::snprintf(hex, sizeof hex, "\\x%02x", c);
      out += hex;
    } else {
      out += ch;
    }
  }
  return out;
}

void log(const char* format, ...) {
  static std::mutex mutex;
  char line[2048];
  va_list args;
  va_start(args, format);
  std::vsnprintf(line, sizeof line, format, args);
  va_end(args);
  const std::string stamp = store::rfc3339(store::now_ms());
  const std::string text = escape_for_log(line);
  std::lock_guard lock(mutex);
  std::fprintf(stderr, "%s %s\n", stamp.c_str(), text.c_str());
}

}  // namespace grainflow::server
