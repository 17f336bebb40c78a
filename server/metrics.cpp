#include "server/metrics.hpp"

#include <charconv>
#include <sstream>

namespace grainflow::server {

namespace {

std::string label(const std::string& v) {
  std::string out;
  for (char c : v) {
    if (c == '\\' || c == '"') out += '\\';
    if (c == '\n') {
      out += "\\n";
      continue;
    }
    out += c;
  }
  return out;
}

// The shortest text that reads back as the same double.
std::string number(double v) {
  char buf[32];
  return std::string(buf, std::to_chars(buf, buf + sizeof buf, v).ptr);
}

}  // namespace

void Metrics::observe_request(const std::string& method, const std::string& route, int status, double seconds) {
  std::lock_guard lock(mutex_);
  ++requests_[{method, route, status}];
  Histogram& h = latency_[route];
  for (std::size_t i = 0; i < latency_buckets.size(); ++i)
    if (seconds <= latency_buckets[i]) ++h.buckets[i];
  ++h.count;
  h.sum += seconds;
}

void Metrics::job_finished(const std::string& outcome) {
  std::lock_guard lock(mutex_);
  ++finished_[outcome];
}

std::string Metrics::render(store::JobStore& store) const {
  std::ostringstream o;
  o << "# HELP grainflow_jobs Jobs in the store by state.\n# TYPE grainflow_jobs gauge\n";
  for (const auto& [state, n] : store.count_by_state())
    o << "grainflow_jobs{state=\"" << store::to_string(state) << "\"} " << n << "\n";
  o << "# HELP grainflow_queue_depth Jobs waiting for a worker.\n# TYPE grainflow_queue_depth gauge\n"
    << "grainflow_queue_depth " << store.queue_depth() << "\n";
  o << "# HELP grainflow_workers Worker threads.\n# TYPE grainflow_workers gauge\n"
    << "grainflow_workers " << workers_ << "\n";
  o << "# HELP grainflow_workers_busy Worker threads running a job.\n# TYPE grainflow_workers_busy gauge\n"
    << "grainflow_workers_busy " << busy_ << "\n";
  o << "# HELP grainflow_lease_renewals_total Leases this process renewed apart from progress writes.\n"
    << "# TYPE grainflow_lease_renewals_total counter\n"
    << "grainflow_lease_renewals_total " << renewals_ << "\n";
  o << "# HELP grainflow_rescues_total Jobs of expired leases (of any node) this process rescued.\n"
    << "# TYPE grainflow_rescues_total counter\n"
    << "grainflow_rescues_total " << rescues_ << "\n";
  o << "# HELP grainflow_particle_steps_total Particle-steps simulated by finished runs.\n"
    << "# TYPE grainflow_particle_steps_total counter\n"
    << "grainflow_particle_steps_total " << particle_steps_ << "\n";
  std::lock_guard lock(mutex_);
  o << "# HELP grainflow_job_runs_total Runs ended by this process, by outcome.\n"
    << "# TYPE grainflow_job_runs_total counter\n";
  for (const auto& [outcome, n] : finished_)
    o << "grainflow_job_runs_total{outcome=\"" << outcome << "\"} " << n << "\n";
  o << "# HELP grainflow_http_requests_total HTTP requests by method, route and status.\n"
    << "# TYPE grainflow_http_requests_total counter\n";
  for (const auto& [key, n] : requests_) {
    const auto& [method, route, status] = key;
    o << "grainflow_http_requests_total{method=\"" << label(method) << "\",route=\"" << label(route) << "\",status=\""
      << status << "\"} " << n << "\n";
  }
  o << "# HELP grainflow_http_request_duration_seconds HTTP request latency by route.\n"
    << "# TYPE grainflow_http_request_duration_seconds histogram\n";
  for (const auto& [route, h] : latency_) {
    const std::string r = label(route);
    for (std::size_t i = 0; i < latency_buckets.size(); ++i)
      o << "grainflow_http_request_duration_seconds_bucket{route=\"" << r << "\",le=\"" << number(latency_buckets[i])
        << "\"} " << h.buckets[i] << "\n";
    o << "grainflow_http_request_duration_seconds_bucket{route=\"" << r << "\",le=\"+Inf\"} " << h.count << "\n"
      << "grainflow_http_request_duration_seconds_sum{route=\"" << r << "\"} " << number(h.sum) << "\n"
      << "grainflow_http_request_duration_seconds_count{route=\"" << r << "\"} " << h.count << "\n";
  }
  return o.str();
}

}  // namespace grainflow::server
