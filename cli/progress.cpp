#include "cli/progress.hpp"

#include <cmath>

namespace grainflow::cli {

const char* phase(const sim::Progress* p, int periods_transient) {
  if (!p) return "settling";
  return p->periods_done < periods_transient ? "transient" : "measuring";
}

std::string clock_text(double seconds) {
  const long s = std::lround(std::max(0.0, seconds));
  char buf[32];
  if (s >= 3600) std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", s / 3600, s / 60 % 60, s % 60);
  else std::snprintf(buf, sizeof buf, "%ld:%02ld", s / 60, s % 60);
  return buf;
}

ProgressReport::ProgressReport(std::FILE* out, bool terminal, int particles, int periods_transient)
    : out_(out),
      terminal_(terminal),
      particles_(particles),
      periods_transient_(periods_transient),
      started_(Clock::now()),
      vibration_started_(started_),
      last_drawn_(started_) {
  if (terminal_) std::fprintf(out_, "\r%s\x1b[K", line(nullptr).c_str());
  std::fflush(out_);
}

std::string ProgressReport::line(const sim::Progress* p) const {
  const auto now = Clock::now();
  const double elapsed = std::chrono::duration<double>(now - started_).count();
  std::string text = phase(p, periods_transient_);
  if (!p) return text + (terminal_ ? " ..." : "");
  char buf[160];
  const double rate = elapsed > 0 ? double(p->steps) * particles_ / elapsed : 0;
  const double vibrating = std::chrono::duration<double>(now - vibration_started_).count();
  const int done = p->periods_done - first_period_;
  const std::string left = done > 0 ? clock_text(vibrating / done * (p->periods_total - p->periods_done)) : "?";
  if (terminal_) {
    constexpr int width = 24;
    const int filled = int(p->fraction * width);
    std::snprintf(buf, sizeof buf, " [%s%s] %d/%d periods, %.3g particle-steps/s, %s left",
                  std::string(filled, '#').c_str(), std::string(width - filled, '.').c_str(), p->periods_done,
                  p->periods_total, rate, left.c_str());
  } else {
    std::snprintf(buf, sizeof buf, " %3d%%: %d/%d periods, %.3g particle-steps/s, %s left",
                  int(p->fraction * 100 + 1e-9), p->periods_done, p->periods_total, rate, left.c_str());
  }
  return (terminal_ ? text : "grainflow run: " + text) + buf;
}

void ProgressReport::update(const sim::Progress& p) {
  const auto now = Clock::now();
  if (first_period_ < 0) {
    first_period_ = p.periods_done;
    vibration_started_ = now;
  }
  if (terminal_) {
    // Ten redraws a second are enough to read and cost nothing.
    if (now - last_drawn_ < std::chrono::milliseconds(100) && p.periods_done < p.periods_total) return;
    last_drawn_ = now;
    std::fprintf(out_, "\r%s\x1b[K", line(&p).c_str());
  } else {
    const int tenths = int(p.fraction * 10 + 1e-9);
    if (tenths <= tenths_shown_) return;
    tenths_shown_ = tenths;
    std::fprintf(out_, "%s\n", line(&p).c_str());
  }
  std::fflush(out_);
}

ProgressReport::~ProgressReport() {
  if (terminal_) std::fprintf(out_, "\n");
  std::fflush(out_);
}

}  // namespace grainflow::cli
