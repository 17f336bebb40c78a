#include "api/onsets.hpp"

#include "api/json_codec.hpp"
#include "api/sweeps.hpp"
#include "sim/onset_study.hpp"
#include "store/clock.hpp"

#include <algorithm>
#include <cmath>
#include <map>

namespace grainflow::api {

using nlohmann::json;
using store::Job;
using store::JobState;
using store::now_ms;
using store::rfc3339;

namespace {

constexpr int max_seeds = 20, max_points = 50, max_runs_per_round = 100, max_max_length = 16;
constexpr double min_tolerance = 0.001, max_particle_steps_budget = 1e18;
// The estimators a study can follow; the first is the default. Studies
// stored before the choice name hinge_J2_corrected and keep it.
constexpr const char* study_methods[] = {"hinge_J2_window", "hinge_J2_corrected"};

// A study's request, defaults filled in, as spec_json keeps it.
struct Spec {
  json base;  // run parameters without gamma and seed
  double from = 0, to = 0;
  int points = 6, seeds = 2, runs_per_round = 6, max_runs = 200, max_length = 4;
  double tolerance = 0.02;
  std::optional<double> max_particle_steps;
  std::string method = study_methods[0];

  sim::StudySettings settings() const {
    return {.gamma_from = from,
            .gamma_to = to,
            .tolerance = tolerance,
            .seeds = seeds,
            .runs_per_round = runs_per_round,
            .max_length = max_length,
            .window = method == "hinge_J2_window"};
  }
  json to_json() const {
    return {{"base", base},
            {"gamma", {{"from", from}, {"to", to}, {"points", points}}},
            {"seeds", seeds},
            {"tolerance", tolerance},
            {"runs_per_round", runs_per_round},
            {"max_length", max_length},
            {"budget",
             {{"max_runs", max_runs},
              {"max_particle_steps", max_particle_steps ? json(*max_particle_steps) : json(nullptr)}}},
            {"method", method}};
  }
  static Spec from_json(const json& j) {
    Spec s;
    s.base = j["base"];
    s.from = j["gamma"]["from"];
    s.to = j["gamma"]["to"];
    s.points = j["gamma"]["points"];
    s.seeds = j["seeds"];
    s.tolerance = j["tolerance"];
    s.runs_per_round = j["runs_per_round"];
    s.max_runs = j["budget"]["max_runs"];
    if (j["budget"]["max_particle_steps"].is_number())
      s.max_particle_steps = j["budget"]["max_particle_steps"].get<double>();
    s.method = j.value("method", std::string("hinge_J2_corrected"));
    // Studies stored before longer runs existed never placed one.
    s.max_length = j.value("max_length", 1);
    return s;
  }
};

// One run of the study: base with this Gamma and seed, measuring `length`
// times base's periods, and its parameters with their defaults (those of
// the job's params_json), for the server's limits. nullopt and errors (named
// as in base, or gamma_field for Gamma) when the parameters are bad.
struct Child {
  Job job;
  sim::Params params;
};
std::optional<Child> child_job(const json& base, double gamma, int seed, int length, std::int64_t now,
                               std::vector<sim::FieldError>& errors, const std::string& gamma_field) {
  json p = base;
  p["gamma"] = gamma;
  p["seed"] = seed;
  if (length > 1) p["periods_measure"] = base.value("periods_measure", 0) * length;
  ParsedParams parsed = params_from_json(p);
  for (sim::FieldError& e : parsed.errors)
    e.field = e.field == "gamma" ? gamma_field : e.field.empty() ? "base" : "base." + e.field;
  if (!parsed.errors.empty()) {
    sim::merge_errors(errors, parsed.errors);
    return std::nullopt;
  }
  const sim::Params params = sim::with_defaults(parsed.params);
  return Child{queued_job(params, now), params};
}

// An integer member in [lo, hi], or its default when absent.
void integer_member(const json& doc, const char* key, const std::string& field, int lo, int hi, int& out,
                    std::vector<sim::FieldError>& errors) {
  if (!doc.contains(key)) return;
  const json& v = doc[key];
  if (!v.is_number_integer() || v.get<std::int64_t>() < lo || v.get<std::int64_t>() > hi)
    errors.push_back({field, "must be an integer from " + std::to_string(lo) + " to " + std::to_string(hi)});
  else out = v.get<int>();
}

void unknown_members(const json& doc, const std::string& prefix, const std::vector<std::string>& known,
                     std::vector<sim::FieldError>& errors) {
  std::string list;
  for (const std::string& k : known) list += (list.empty() ? "" : ", ") + k;
  for (const auto& [key, value] : doc.items())
    if (std::find(known.begin(), known.end(), key) == known.end())
      errors.push_back({prefix + key, "unknown member; use " + list});
}

// The children grouped by Gamma, in increasing Gamma.
std::map<double, std::vector<const Job*>> by_gamma(const std::vector<Job>& children) {
  std::map<double, std::vector<const Job*>> points;
  for (const Job& j : children) points[json::parse(j.params_json).value("gamma", 0.0)].push_back(&j);
  return points;
}

std::vector<sim::CorrectedPoint> corrected_points(const std::map<double, std::vector<const Job*>>& points,
                                                  const json& base) {
  const int base_periods = std::max(1, base.value("periods_measure", 1));
  std::vector<sim::CorrectedPoint> out;
  for (const auto& [gamma, jobs] : points) {
    int longest = 1;
    for (const Job* j : jobs)
      longest = std::max(longest, json::parse(j->params_json).value("periods_measure", 0) / base_periods);
    out.push_back({gamma, results(jobs, "J2_corrected"), results(jobs, "J2_corrected_stderr"), longest});
  }
  return out;
}

// Particle-steps simulated by the succeeded children (steps x particles of each).
double particle_steps(const std::vector<Job>& children) {
  double total = 0;
  for (const Job& j : children)
    if (j.state == JobState::succeeded && j.result_json)
      total += json::parse(*j.result_json).value("steps", 0.0) * json::parse(j.params_json).value("particles", 0.0);
  return total;
}

json estimate_json(const sim::StudyDecision& d, const std::string& method) {
  json g = onset_json(d.estimate, method);
  g.erase("description");
  if (d.estimate.found) g["width"] = d.band_width;
  g["bracketed"] = d.bracketed;
  g["stable"] = d.stable;
  return g;
}

// The Gamma_c of the last round decided, when it found an onset.
std::optional<double> previous_gamma_c(const json& history) {
  if (history.empty()) return std::nullopt;
  const json& g = history.back().value("gamma_c", json(nullptr));
  if (!g.is_object() || !g.value("found", false) || !g.contains("value")) return std::nullopt;
  return g["value"].get<double>();
}

// The runs the budget still allows: the rest of max_runs, and of
// max_particle_steps at the mean cost of a run so far.
int runs_left(const Spec& spec, const std::vector<Job>& children, double spent) {
  int left = spec.max_runs - int(children.size());
  int succeeded = 0;
  for (const Job& j : children) succeeded += j.state == JobState::succeeded;
  if (spec.max_particle_steps && succeeded > 0 && spent > 0)
    left = std::min<double>(left, std::floor((*spec.max_particle_steps - spent) / (spent / succeeded)));
  return std::max(left, 0);
}

int advance_one(store::JobStore& store, const std::string& id) {
  const std::optional<store::Onset> onset = store.get_onset(id);
  if (!onset || onset->finished_state || onset->cancel_requested) return 0;
  const std::vector<Job> children = store.onset_children(id);
  for (const Job& j : children)
    if (!store::is_terminal(j.state)) return 0;  // the round is still running
  const Spec spec = Spec::from_json(json::parse(onset->spec_json));
  json history = json::parse(onset->history_json);
  const double spent = particle_steps(children);
  json entry = {{"round", onset->rounds}, {"runs", children.size()}, {"particle_steps", spent}};

  store::OnsetRound round;
  round.after_rounds = onset->rounds;
  const auto failed_child =
      std::find_if(children.begin(), children.end(), [](const Job& j) { return j.state == JobState::failed; });
  if (failed_child != children.end()) {
    entry["stop"] = "failed";
    entry["reason"] = "run " + failed_child->id + " failed: " + failed_child->error.value_or("");
    round.finished_state = "failed";
  } else {
    const std::map<double, std::vector<const Job*>> points = by_gamma(children);
    const sim::StudyDecision d = sim::plan_next_round(corrected_points(points, spec.base), spec.settings(),
                                                      runs_left(spec, children, spent), previous_gamma_c(history));
    entry["gamma_c"] = estimate_json(d, spec.method);
    entry["reason"] = d.reason;
    entry["stop"] = d.stop == sim::StudyStop::none ? json(nullptr) : json(sim::to_string(d.stop));
    json next = json::array();
    std::vector<sim::FieldError> errors;
    const std::int64_t now = now_ms();
    for (const sim::Placement& p : d.next) {
      next.push_back({{"gamma", p.gamma}, {"runs", p.runs}, {"length", p.length}});
      // New seeds after the highest used at this Gamma, so no run repeats another.
      int seed = 0;
      if (auto it = points.find(p.gamma); it != points.end())
        for (const Job* j : it->second) seed = std::max(seed, json::parse(j->params_json).value("seed", 0));
      for (int k = 0; k < p.runs; ++k)
        if (auto child = child_job(spec.base, p.gamma, seed + 1 + k, p.length, now, errors, "gamma"))
          round.children.push_back(std::move(child->job));
    }
    entry["next"] = next;
    if (!errors.empty()) {
      round.children.clear();
      entry["stop"] = "failed";
      entry["reason"] = "the next round's parameters are invalid: " + errors[0].field + " " + errors[0].message;
      round.finished_state = "failed";
    } else if (d.stop != sim::StudyStop::none) {
      round.finished_state = "succeeded";
    }
  }
  history.push_back(entry);
  round.history_json = history.dump();
  const int queued = int(round.children.size());
  return store.advance_onset(id, round, now_ms()) ? queued : 0;
}

std::string onset_state(const store::Onset& onset, const std::vector<Job>& children) {
  if (onset.finished_state) return *onset.finished_state;
  const bool all_terminal =
      std::all_of(children.begin(), children.end(), [](const Job& j) { return store::is_terminal(j.state); });
  if (onset.cancel_requested) return all_terminal ? "cancelled" : "running";
  const bool started = onset.rounds > 1 || std::any_of(children.begin(), children.end(),
                                                       [](const Job& j) { return j.state != JobState::queued; });
  return started ? "running" : "queued";
}

}  // namespace

int advance_onsets(store::JobStore& store, const std::optional<std::string>& onset_id) {
  int queued = 0;
  for (const std::string& id : onset_id ? std::vector<std::string>{*onset_id} : store.unfinished_onsets())
    queued += advance_one(store, id);
  return queued;
}

OnsetService::OnsetService(store::JobStore& store, Limits limits, OnsetLimits onset_limits,
                           std::function<void()> on_submit, std::function<void(const std::string&)> on_cancel)
    : store_(store),
      limits_(limits),
      onset_limits_(onset_limits),
      on_submit_(std::move(on_submit)),
      on_cancel_(std::move(on_cancel)) {}

Reply OnsetService::create(const std::string& body, const std::optional<std::string>& idempotency_key) {
  json doc;
  if (auto problem = parse_request(body, idempotency_key, doc)) return Reply::of(*problem);
  if (!doc.is_object())
    return Reply::of(validation_failed({{"",
                                         "the body must be a JSON object: {\"base\": {...}, \"gamma\": {\"from\": 1.0, "
                                         "\"to\": 2.0}, \"tolerance\": 0.02, \"budget\": {\"max_runs\": 100}}"}}));
  std::vector<sim::FieldError> errors;
  unknown_members(doc, "", {"base", "gamma", "seeds", "tolerance", "budget", "runs_per_round", "method", "max_length"},
                  errors);
  Spec spec;
  spec.base = doc.value("base", json::object());
  if (!spec.base.is_object()) errors.push_back({"base", "must be an object of run parameters"});
  else
    for (const char* set_here : {"gamma", "seed"}) spec.base.erase(set_here);

  const json gamma = doc.value("gamma", json(nullptr));
  if (!gamma.is_object()) {
    errors.push_back({"gamma",
                      "must be {\"from\": number, \"to\": number} with optional \"points\" (the coarse grid, "
                      "3 to " +
                          std::to_string(max_points) + ")"});
  } else {
    unknown_members(gamma, "gamma.", {"from", "to", "points"}, errors);
    for (const char* key : {"from", "to"})
      if (!gamma.contains(key) || !gamma[key].is_number())
        errors.push_back({std::string("gamma.") + key, "must be a number"});
    if (gamma.value("from", json()).is_number() && gamma.value("to", json()).is_number()) {
      spec.from = gamma["from"];
      spec.to = gamma["to"];
      if (!(spec.to > spec.from)) errors.push_back({"gamma.to", "must be greater than gamma.from"});
    }
    integer_member(gamma, "points", "gamma.points", 3, max_points, spec.points, errors);
  }
  integer_member(doc, "seeds", "seeds", 1, max_seeds, spec.seeds, errors);
  integer_member(doc, "max_length", "max_length", 1, max_max_length, spec.max_length, errors);
  if (doc.contains("method")) {
    const json& m = doc["method"];
    if (!m.is_string() ||
        std::find(std::begin(study_methods), std::end(study_methods), m.get<std::string>()) == std::end(study_methods))
      errors.push_back({"method", "must be \"hinge_J2_window\" (the default) or \"hinge_J2_corrected\""});
    else spec.method = m;
  }
  spec.runs_per_round = 3 * spec.seeds;
  integer_member(doc, "runs_per_round", "runs_per_round", spec.seeds, std::max(spec.seeds, max_runs_per_round),
                 spec.runs_per_round, errors);
  if (doc.contains("tolerance")) {
    const double width = spec.to > spec.from ? spec.to - spec.from : 0;
    const json& t = doc["tolerance"];
    if (!t.is_number() || !(t.get<double>() >= min_tolerance) || (width > 0 && !(t.get<double>() <= width)))
      errors.push_back({"tolerance", "must be a number from " + json(min_tolerance).dump() + " to the range's width" +
                                         (width > 0 ? " (gamma.to - gamma.from = " + json(width).dump() + ")" : "")});
    else spec.tolerance = t;
  }
  const int max_runs = onset_limits_.max_runs;
  if (doc.contains("budget")) {
    const json& b = doc["budget"];
    if (!b.is_object()) {
      errors.push_back({"budget", "must be {\"max_runs\": integer, \"max_particle_steps\": number}"});
    } else {
      unknown_members(b, "budget.", {"max_runs", "max_particle_steps"}, errors);
      integer_member(b, "max_runs", "budget.max_runs", 1, max_runs, spec.max_runs, errors);
      if (b.contains("max_particle_steps")) {
        const json& ps = b["max_particle_steps"];
        if (!ps.is_number() || !(ps.get<double>() > 0) || !(ps.get<double>() <= max_particle_steps_budget))
          errors.push_back({"budget.max_particle_steps",
                            "must be a number above 0 and at most " + json(max_particle_steps_budget).dump()});
        else spec.max_particle_steps = ps.get<double>();
      }
    }
  }
  if (errors.empty() && spec.points * spec.seeds > spec.max_runs)
    errors.push_back({"budget.max_runs", "must be at least the coarse round's gamma.points x seeds = " +
                                             std::to_string(spec.points * spec.seeds) + " runs"});
  if (errors.empty() && spec.points * spec.seeds > limits_.max_queued)
    errors.push_back(
        {"gamma.points", "the coarse round of gamma.points x seeds = " + std::to_string(spec.points * spec.seeds) +
                             " runs is more than this server queues (" + std::to_string(limits_.max_queued) + ")"});
  if (!errors.empty()) return Reply::of(validation_failed(errors));

  std::vector<Job> children;
  std::vector<sim::Params> children_params;
  const std::int64_t now = now_ms();
  const std::vector<double> grid = sim::coarse_grid(spec.from, spec.to, spec.points);
  for (std::size_t i = 0; i < grid.size(); ++i)
    for (int seed = 1; seed <= spec.seeds; ++seed) {
      // A Gamma inside the range is bad only when an end is: named by the lower one.
      const std::string field = i + 1 == grid.size() ? "gamma.to" : "gamma.from";
      if (auto child = child_job(spec.base, grid[i], seed, 1, now, errors, field)) {
        children.push_back(std::move(child->job));
        children_params.push_back(std::move(child->params));
      }
    }
  if (!errors.empty()) return Reply::of(validation_failed(errors));
  for (const sim::Params& params : children_params)
    if (auto problem = check_limits(limits_, params)) return Reply::of(*problem);

  // The spec as understood, defaults filled in: what a reader needs to repeat it.
  spec.base = json::parse(children.front().params_json);
  for (const char* set_here : {"gamma", "seed"}) spec.base.erase(set_here);
  // The longest run this server's limits allow at both ends of the range,
  // at most max_length times the base.
  const auto allowed = [&](int length) {
    for (double g : {grid.front(), grid.back()}) {
      std::vector<sim::FieldError> ignored;
      const auto run = child_job(spec.base, g, 1, length, now, ignored, "gamma");
      if (!run || check_limits(limits_, run->params)) return false;
    }
    return true;
  };
  while (spec.max_length > 1 && !allowed(spec.max_length)) --spec.max_length;
  store::Onset onset;
  onset.id = new_id();
  onset.spec_json = spec.to_json().dump();
  onset.idempotency_key = idempotency_key;
  onset.request_fingerprint = onset.spec_json;
  onset.created_at_ms = now;

  if (!idempotency_key || !store_.get_onset_by_key(*idempotency_key)) {
    const std::int64_t waiting = store_.queue_depth(), adding = std::int64_t(children.size());
    if (waiting + adding > limits_.max_queued) return Reply::of(queue_full(limits_, waiting, adding));
  }
  try {
    const store::CreateOnsetOutcome out = store_.create_onset(onset, children);
    Reply r = Reply::ok(onset_to_json(out.onset, true), out.created ? 201 : 200);
    r.headers.emplace_back("Location", "/v1/onsets/" + out.onset.id);
    if (out.created && on_submit_)
      for (std::size_t i = 0; i < children.size() && i < 64; ++i) on_submit_();
    return r;
  } catch (const store::IdempotencyConflict&) {
    return Reply::of({422, "Idempotency key reused",
                      "the Idempotency-Key was used before with another onset study; use a new key for a new study"});
  }
}

json OnsetService::onset_to_json(const store::Onset& onset, bool with_points) {
  const std::vector<Job> children = store_.onset_children(onset.id);
  const Spec spec = Spec::from_json(json::parse(onset.spec_json));
  std::map<std::string, int> by_state;
  for (const char* s : {"queued", "running", "succeeded", "failed", "cancelled"}) by_state[s] = 0;
  int finished = 0;
  for (const Job& j : children) {
    ++by_state[std::string(store::to_string(j.state))];
    finished += store::is_terminal(j.state);
  }
  const double spent = particle_steps(children);
  const json history = json::parse(onset.history_json);
  const std::string base = "/v1/onsets/" + onset.id;
  json j = {
      {"id", onset.id},
      {"state", onset_state(onset, children)},
      {"created_at", rfc3339(onset.created_at_ms)},
      {"finished_at", onset.finished_at_ms ? json(rfc3339(*onset.finished_at_ms)) : json(nullptr)},
      {"cancel_requested", onset.cancel_requested},
      {"spec", spec.to_json()},
      {"progress",
       {{"rounds", onset.rounds},
        {"runs_total", children.size()},
        {"runs_finished", finished},
        {"runs_by_state", by_state},
        {"max_runs", spec.max_runs},
        {"particle_steps", spent},
        {"max_particle_steps", spec.max_particle_steps ? json(*spec.max_particle_steps) : json(nullptr)}}},
      {"gamma_c", history.empty() || !history.back().contains("gamma_c") ? json(nullptr) : history.back()["gamma_c"]},
      {"outcome", nullptr},
      {"links", {{"self", base}}}};
  if (onset.finished_state) {
    const json& last = history.back();
    j["outcome"] = {{"stop", last["stop"]}, {"reason", last["reason"]}, {"converged", last["stop"] == "tolerance"}};
  }
  if (!with_points) return j;
  json points = json::array();
  for (const auto& [gamma, jobs] : by_gamma(children)) {
    json ids = json::array(), seeds = json::array();
    for (const Job* job : jobs) {
      ids.push_back(job->id);
      seeds.push_back(json::parse(job->params_json).value("seed", 0));
    }
    const std::vector<double> J = results(jobs, "J"), J_se = results(jobs, "J_stderr"),
                              J2c = results(jobs, "J2_corrected"), J2c_se = results(jobs, "J2_corrected_stderr");
    points.push_back({{"gamma", gamma},
                      {"seeds", seeds},
                      {"J", stats_json(J, &J_se)},
                      {"J_corrected", corrected_json(J2c, J2c_se)},
                      {"J2_corrected", stats_json(J2c, &J2c_se)},
                      {"jobs", ids}});
  }
  j["points"] = std::move(points);
  j["history"] = history;
  return j;
}

Reply OnsetService::get(const std::string& id) {
  const std::optional<store::Onset> onset = store_.get_onset(id);
  if (!onset) return Reply::of(not_found("no onset study with id " + id));
  return Reply::ok(onset_to_json(*onset, true));
}

Reply OnsetService::list(const ListQuery& q) {
  std::int64_t limit = 0;
  std::optional<std::int64_t> before;
  if (auto problem = page_query(q, limit, before)) return Reply::of(*problem);
  const store::OnsetPage page = store_.list_onsets(limit, before);
  json onsets = json::array();
  for (const store::Onset& o : page.onsets) onsets.push_back(onset_to_json(o, false));
  return Reply::ok(
      {{"onsets", std::move(onsets)},
       {"next_page_token", page.next_before_seq ? json(page_token(*page.next_before_seq)) : json(nullptr)}});
}

Reply OnsetService::cancel(const std::string& id) {
  if (!store_.get_onset(id)) return Reply::of(not_found("no onset study with id " + id));
  for (const std::string& running : store_.request_onset_cancel(id, now_ms()))
    if (on_cancel_) on_cancel_(running);
  return get(id);
}

}  // namespace grainflow::api
