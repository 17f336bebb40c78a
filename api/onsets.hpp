#pragma once
// Adaptive onset studies (docs/statistics.md, "The adaptive onset study"):
// a coarse Gamma sweep, then round after round of new points placed by
// sim::plan_next_round from the results so far, until the Gamma_c band is
// within the tolerance or the budget is spent. The children are ordinary
// jobs run by the workers. The study's state (its rounds and each round's
// estimate) is in the store, and every next round is decided from the
// stored results of the children, by whichever node sees a round complete
// (advance_onsets): a restart or the loss of a node loses nothing.

#include "api/jobs.hpp"

#include <functional>
#include <optional>
#include <string>

namespace grainflow::api {

struct OnsetLimits {
  int max_runs = 2'000;  // the largest budget.max_runs
};

class OnsetService {
 public:
  OnsetService(store::JobStore&, Limits, OnsetLimits, std::function<void()> on_submit,
               std::function<void(const std::string&)> on_cancel);

  Reply create(const std::string& body, const std::optional<std::string>& idempotency_key);
  Reply get(const std::string& id);
  Reply list(const ListQuery&);  // state is not a filter here
  Reply cancel(const std::string& id);

 private:
  nlohmann::json onset_to_json(const store::Onset&, bool with_points);

  store::JobStore& store_;
  Limits limits_;
  OnsetLimits onset_limits_;
  std::function<void()> on_submit_;
  std::function<void(const std::string&)> on_cancel_;
};

// Decides the next round of each study (all unfinished ones, or only
// `onset_id`) whose every child has finished: queues its runs, or records
// why it stops. Safe to call from any number of threads and nodes at once
// (store::JobStore::advance_onset compares and sets the round). Returns
// the runs queued.
int advance_onsets(store::JobStore&, const std::optional<std::string>& onset_id = std::nullopt);

}  // namespace grainflow::api
