#pragma once
// Parameter sweeps: one child job per combination of Gamma, seed,
// restitution and collision time, run by the same workers as any job; the
// sweep's table (J and R over seeds per point) and its Gamma_c estimate are
// computed from the children's results whenever it is read.

#include "api/jobs.hpp"
#include "sim/onset.hpp"

#include <functional>
#include <string>
#include <vector>

namespace grainflow::api {

// The tables of sweeps and onset studies, shared.
// A point's seed mean with its sample standard deviation, and with errors
// its standard error (sim::seed_mean).
nlohmann::json stats_json(const std::vector<double>& values, const std::vector<double>* errors = nullptr);
// J_corrected of a point from its seeds' J2_corrected and their errors.
nlohmann::json corrected_json(const std::vector<double>& J2, const std::vector<double>& J2_stderr);
// psi6_settled and psi6_mean of a point's succeeded jobs over their seeds.
nlohmann::json order_json(const std::vector<const store::Job*>& jobs);
// A Gamma_c estimate of `method` ("hinge_J2_window", "hinge_J2_corrected" or "hinge_J") as the documents show it.
nlohmann::json onset_json(const sim::OnsetEstimate&, const std::string& method);
// The same with first_significant_gamma, and for hinge_J2_window its
// cutoffs and cutoff_gamma_c.
nlohmann::json onset_json(const sim::CorrectedOnsetEstimate&, const std::string& method);
// The result value `key` of each succeeded job; a null or absent one reads as 0.
std::vector<double> results(const std::vector<const store::Job*>& jobs, const char* key);

// The limit (1-100, default 20) and page token of a list query, or the problem with them.
std::optional<Problem> page_query(const ListQuery&, std::int64_t& limit, std::optional<std::int64_t>& before);

struct SweepLimits {
  int max_children = 2'000;
};

class SweepService {
 public:
  SweepService(store::JobStore&, Limits, SweepLimits, std::function<void()> on_submit,
               std::function<void(const std::string&)> on_cancel);

  Reply create(const std::string& body, const std::optional<std::string>& idempotency_key);
  Reply get(const std::string& id);
  Reply list(const ListQuery&);  // state is not a filter here
  Reply cancel(const std::string& id);
  Reply curve_svg(const std::string& id, const std::string& quantity);  // "J" or "R"

 private:
  nlohmann::json sweep_to_json(const store::Sweep&, bool with_curves);

  store::JobStore& store_;
  Limits limits_;
  SweepLimits sweep_limits_;
  std::function<void()> on_submit_;
  std::function<void(const std::string&)> on_cancel_;
};

}  // namespace grainflow::api
