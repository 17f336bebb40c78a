#pragma once
// Parameter sweeps: one child job per combination of Gamma, seed,
// restitution and collision time, run by the same workers as any job; the
// sweep's table (J and R over seeds per point) and its Gamma_c estimate are
// computed from the children's results whenever it is read.

#include "api/jobs.hpp"

#include <functional>
#include <string>

namespace grainflow::api {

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
