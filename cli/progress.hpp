#pragma once
// The progress of `grainflow run` on stderr, so stdout stays the result's
// JSON alone: on a terminal one bar redrawn in place (phase, periods done of
// the total, particle-steps per second, time left), otherwise a line at
// every tenth of the periods, for logs.

#include "sim/run.hpp"

#include <chrono>
#include <cstdio>
#include <string>

namespace grainflow::cli {

// "settling" before the first report, "transient" until the sample that
// starts the measurement (periods_transient), "measuring" after it.
const char* phase(const sim::Progress*, int periods_transient);

// 75 -> "1:15", 3725 -> "1:02:05".
std::string clock_text(double seconds);

class ProgressReport {
 public:
  ProgressReport(std::FILE* out, bool terminal, int particles, int periods_transient);
  // Ends the bar's line, also when the run ends with an exception, so that
  // its message starts a line of its own.
  ~ProgressReport();
  ProgressReport(const ProgressReport&) = delete;
  ProgressReport& operator=(const ProgressReport&) = delete;
  void update(const sim::Progress&);

 private:
  using Clock = std::chrono::steady_clock;
  std::string line(const sim::Progress*) const;

  std::FILE* out_;
  bool terminal_;
  int particles_, periods_transient_;
  Clock::time_point started_, vibration_started_, last_drawn_;
  int first_period_ = -1;  // periods_done at the first report (0, or a checkpoint's)
  int tenths_shown_ = 0;
};

}  // namespace grainflow::cli
