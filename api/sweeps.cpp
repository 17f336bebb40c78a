#include "api/sweeps.hpp"

#include "api/json_codec.hpp"
#include "api/svg.hpp"
#include "sim/onset.hpp"
#include "store/clock.hpp"

#include <cmath>
#include <map>
#include <set>

namespace grainflow::api {

using nlohmann::json;
using store::Job;
using store::JobState;
using store::now_ms;
using store::rfc3339;

namespace {

// The axes a sweep may vary; every other parameter comes from `base`.
constexpr const char* axis_names[] = {"gamma", "seeds", "restitution", "collision_time"};

// A range {"from", "to", "step"} as its values, to 12 significant digits so
// that 0.1 steps read 0.3, not 0.30000000000000004.
std::vector<double> range_values(double from, double to, double step) {
  std::vector<double> v;
  const double n = std::floor((to - from) / step + 1e-9);
  for (int i = 0; i <= int(n); ++i) {
    const double x = from + i * step;
    const double scale = std::pow(10.0, 11 - std::floor(std::log10(std::max(std::abs(x), 1e-300))));
    v.push_back(x == 0 ? 0 : std::round(x * scale) / scale);
  }
  return v;
}

struct Axes {
  std::vector<json> gamma, seeds, restitution, collision_time;  // each empty when not swept
};

// A list of numbers or a {"from","to","step"} range; adds errors under `name`.
std::vector<json> axis_values(const json& v, const std::string& name, bool integers,
                              std::vector<sim::FieldError>& errors, int max_values) {
  std::vector<json> out;
  if (v.is_array()) {
    if (v.empty()) errors.push_back({name, "must not be empty"});
    for (const json& x : v) {
      if (!x.is_number() || (integers && !x.is_number_integer())) {
        errors.push_back({name, std::string("must hold ") + (integers ? "integers" : "numbers") + ", got " + x.dump()});
        return {};
      }
      out.push_back(x);
    }
  } else if (v.is_object() && !integers) {
    const std::size_t before = errors.size();
    for (const auto& [key, value] : v.items())
      if (key != "from" && key != "to" && key != "step")
        errors.push_back({name + "." + key, "unknown member; use from, to, step"});
    for (const char* key : {"from", "to", "step"})
      if (!v.contains(key) || !v[key].is_number()) errors.push_back({name + "." + key, "must be a number"});
    if (errors.size() > before) return {};
    const double from = v["from"], to = v["to"], step = v["step"];
    if (!(step > 0)) errors.push_back({name + ".step", "must be > 0"});
    else if (!(to >= from)) errors.push_back({name + ".to", "must be >= from"});
    else if ((to - from) / step + 1 > max_values)
      errors.push_back({name, "gives more than " + std::to_string(max_values) + " values"});
    else
      for (double x : range_values(from, to, step)) out.emplace_back(x);
  } else {
    errors.push_back({name, integers ? "must be a count or a list of integers"
                                     : "must be a list of numbers or {\"from\", \"to\", \"step\"}"});
  }
  if (int(out.size()) > max_values) errors.push_back({name, "has more than " + std::to_string(max_values) + " values"});
  return out;
}

constexpr const char* onset_methods[] = {"hinge_J2_window", "hinge_J2_corrected", "hinge_J"};

// The method a sweep's gamma_c follows; sweeps from before the choice
// existed take the default.
std::string spec_method(const store::Sweep& sweep) {
  return json::parse(sweep.spec_json).value("onset_method", std::string(onset_methods[0]));
}

// The sweep's state from its children's.
std::string sweep_state(const std::vector<Job>& children, bool cancel_requested) {
  bool all_terminal = true, any_started = false, any_failed = false, any_cancelled = false;
  for (const Job& j : children) {
    all_terminal = all_terminal && store::is_terminal(j.state);
    any_started = any_started || j.state != JobState::queued;
    any_failed = any_failed || j.state == JobState::failed;
    any_cancelled = any_cancelled || j.state == JobState::cancelled;
  }
  if (all_terminal) {
    if (cancel_requested || any_cancelled) return "cancelled";
    return any_failed ? "failed" : "succeeded";
  }
  return any_started ? "running" : "queued";
}

struct Curve {
  double restitution, collision_time;
  std::map<double, std::vector<const Job*>> by_gamma;
};

std::vector<Curve> curves_of(const std::vector<Job>& children) {
  std::vector<Curve> curves;
  for (const Job& j : children) {
    // With (stiffness, damping) or omega0 in base the children have no
    // restitution, collision_time or gamma: one curve, one point, keyed 0.
    const sim::Params p = job_params(j);
    const double e = p.restitution.value_or(0), t = p.collision_time.value_or(0);
    auto it = std::find_if(curves.begin(), curves.end(),
                           [&](const Curve& c) { return c.restitution == e && c.collision_time == t; });
    if (it == curves.end()) it = curves.insert(curves.end(), Curve{e, t, {}});
    it->by_gamma[p.gamma.value_or(0)].push_back(&j);
  }
  return curves;
}

}  // namespace

// The seed mean with its sample standard deviation, and with errors its
// standard error (sim::seed_mean).
json stats_json(const std::vector<double>& values, const std::vector<double>* errors) {
  const sim::PointStats s = sim::aggregate(sim::SweepPoint{0, values});
  json j = {{"mean", s.mean}, {"std", s.std}, {"count", s.count}};
  if (errors) {
    const sim::SeedMean m = sim::seed_mean(values, *errors);
    j["stderr"] = m.stderr_of_mean;
    j["stderr_between"] = m.between;
    j["stderr_within"] = m.within;
  }
  return j;
}

// J_corrected of a point: sqrt of the seed mean of J2_corrected (the signed
// values, so the mean is unbiased), with the band's upper half-width as its
// error, as for one run (docs/statistics.md).
json corrected_json(const std::vector<double>& J2, const std::vector<double>& J2_stderr) {
  const sim::SeedMean m = sim::seed_mean(J2, J2_stderr);
  const double Jc = std::sqrt(std::max(m.mean, 0.0));
  return {{"mean", Jc}, {"stderr", std::sqrt(std::max(m.mean, 0.0) + m.stderr_of_mean) - Jc}, {"count", m.count}};
}

// The order of a point's beds over its seeds: psi6_settled (mean, std and
// the standard error std / sqrt(count) of the mean) and psi6_mean (with each
// run's blocking error, sim::seed_mean; a run too short for one counts 0).
json order_json(const std::vector<const Job*>& jobs) {
  json settled = stats_json(results(jobs, "psi6_settled"));
  const int count = settled["count"];
  settled["stderr"] = count > 1 ? settled["std"].get<double>() / std::sqrt(double(count)) : 0.0;
  const std::vector<double> mean = results(jobs, "psi6_mean"), mean_se = results(jobs, "psi6_stderr");
  return {{"psi6_settled", std::move(settled)}, {"psi6_mean", stats_json(mean, &mean_se)}};
}

json onset_json(const sim::OnsetEstimate& est, const std::string& method) {
  json g = {{"found", est.found}, {"method", method}, {"reason", est.reason}};
  if (method == "hinge_J")
    g["description"] =
        "hinge fit J = J0 + A max(0, Gamma - Gamma_c) to the seed means of J, unweighted; bootstrap over seeds. "
        "J carries the finite-run noise, so this Gamma_c moves with the run length";
  else if (method == "hinge_J2_window")
    g["description"] =
        "the hinge_J2_corrected fit on the points up to each of the 3 smallest upper cut-offs whose fit has a "
        "significant rise seen at 2 or more Gammas above the kink; value: the median cut-off's Gamma_c; band: "
        "16th-84th percentiles of the parametric bootstrap pooled over the cut-offs, so it holds the fit range's "
        "model error as well as the noise (docs/statistics.md)";
  else
    g["description"] =
        "hinge fit J2_corrected = J0 + A max(0, Gamma - Gamma_c) to the seed means of the noise-corrected J^2, "
        "weighted by 1/stderr^2; band: 16th-84th percentiles of a parametric bootstrap of the point means "
        "from their standard errors (docs/statistics.md)";
  if (est.found) {
    g["value"] = est.fit.gamma_c;
    g["std"] = est.gamma_c_std;
    g["p16"] = est.gamma_c_p16;
    g["p84"] = est.gamma_c_p84;
    g["J0"] = est.fit.j0;
    g["slope"] = est.fit.slope;
  }
  return g;
}

json onset_json(const sim::CorrectedOnsetEstimate& est, const std::string& method) {
  json g = onset_json(static_cast<const sim::OnsetEstimate&>(est), method);
  g["first_significant_gamma"] = est.has_first_significant ? json(est.first_significant) : json(nullptr);
  if (!est.cutoffs.empty()) {
    g["cutoffs"] = est.cutoffs;
    g["cutoff_gamma_c"] = est.cutoff_gamma_c;
  }
  if (est.found) {
    g["chi2"] = est.chi2;
    g["dof"] = est.dof;
    g["misfit"] = est.misfit;
    if (est.misfit) g["onset_bracket"] = {est.bracket_from, est.bracket_to};
  }
  return g;
}

// One value per succeeded child; a null or absent value (a run too short
// for error bars, or one from before they existed) reads as 0.
std::vector<double> results(const std::vector<const Job*>& jobs, const char* key) {
  std::vector<double> v;
  for (const Job* j : jobs)
    if (j->state == JobState::succeeded && j->result_json) {
      const json r = json::parse(*j->result_json);
      v.push_back(r.contains(key) && r[key].is_number() ? r[key].get<double>() : 0.0);
    }
  return v;
}

SweepService::SweepService(store::JobStore& store, Limits limits, SweepLimits sweep_limits,
                           std::function<void()> on_submit, std::function<void(const std::string&)> on_cancel)
    : store_(store),
      limits_(limits),
      sweep_limits_(sweep_limits),
      on_submit_(std::move(on_submit)),
      on_cancel_(std::move(on_cancel)) {}

Reply SweepService::create(const std::string& body, const std::optional<std::string>& idempotency_key) {
  json doc;
  if (auto problem = parse_request(body, idempotency_key, doc)) return Reply::of(*problem);
  std::vector<sim::FieldError> errors;
  if (!doc.is_object())
    return Reply::of(
        validation_failed({{"", "the body must be a JSON object: {\"base\": {...}, \"gamma\": [...], \"seeds\": N}"}}));
  for (const auto& [key, value] : doc.items())
    if (key != "base" && key != "onset_method" &&
        std::find(std::begin(axis_names), std::end(axis_names), key) == std::end(axis_names))
      errors.push_back(
          {key, "unknown member; a sweep has base, gamma, seeds, restitution, collision_time, onset_method"});
  const json method = doc.value("onset_method", json(onset_methods[0]));
  if (!method.is_string() || std::find(std::begin(onset_methods), std::end(onset_methods), method.get<std::string>()) ==
                                 std::end(onset_methods))
    errors.push_back(
        {"onset_method", "must be \"hinge_J2_window\" (the default), \"hinge_J2_corrected\" or \"hinge_J\""});
  const json base = doc.value("base", json::object());
  if (!base.is_object()) errors.push_back({"base", "must be an object of run parameters"});

  // Every child waits in the queue at first: a sweep beyond --max-queued
  // could never be taken, and is refused as too large, not as "retry later".
  const int max = int(std::min<std::int64_t>(sweep_limits_.max_children, limits_.max_queued));
  const std::string max_why = max < sweep_limits_.max_children
                                  ? " (the queue of this server holds at most " + std::to_string(max) + " jobs)"
                                  : "";
  Axes axes;
  if (doc.contains("gamma")) axes.gamma = axis_values(doc["gamma"], "gamma", false, errors, max);
  if (doc.contains("restitution"))
    axes.restitution = axis_values(doc["restitution"], "restitution", false, errors, max);
  if (doc.contains("collision_time"))
    axes.collision_time = axis_values(doc["collision_time"], "collision_time", false, errors, max);
  if (doc.contains("seeds")) {
    const json& s = doc["seeds"];
    if (s.is_number_integer()) {
      if (s.get<std::int64_t>() < 1 || s.get<std::int64_t>() > max)
        errors.push_back({"seeds", "a count must be from 1 to " + std::to_string(max) + max_why});
      else
        for (int i = 1; i <= s.get<int>(); ++i) axes.seeds.emplace_back(i);
    } else {
      axes.seeds = axis_values(s, "seeds", true, errors, max);
    }
  }
  if (!errors.empty()) return Reply::of(validation_failed(errors));

  const auto or_base = [&](const std::vector<json>& axis, const char* name) {
    return axis.empty() ? std::vector<json>{base.is_object() && base.contains(name) ? base[name] : json(nullptr)}
                        : axis;
  };
  const std::vector<json> gammas = or_base(axes.gamma, "gamma"), seeds = or_base(axes.seeds, "seed"),
                          es = or_base(axes.restitution, "restitution"),
                          ts = or_base(axes.collision_time, "collision_time");
  const double combinations = double(gammas.size()) * seeds.size() * es.size() * ts.size();
  if (combinations > max)
    return Reply::of(
        validation_failed({{"gamma", "the sweep has " + json(combinations).dump() + " combinations; at most " +
                                         std::to_string(max) + " are allowed" + max_why}}));

  std::vector<Job> children;
  std::vector<sim::FieldError> child_errors;  // each field once, from the first child that has it
  const std::int64_t now = now_ms();
  for (const json& e : es)
    for (const json& t : ts)
      for (const json& g : gammas)
        for (const json& seed : seeds) {
          json p = base;
          for (const auto& [name, value] :
               {std::pair{"gamma", g}, {"seed", seed}, {"restitution", e}, {"collision_time", t}})
            if (!value.is_null()) p[name] = value;
          ParsedParams parsed = params_from_json(p);
          if (!parsed.errors.empty()) {
            // A bad swept value is named by its axis, anything else by its place in base.
            for (sim::FieldError& err : parsed.errors) {
              const bool swept = (err.field == "gamma" && !axes.gamma.empty()) ||
                                 (err.field == "seed" && !axes.seeds.empty()) ||
                                 (err.field == "restitution" && !axes.restitution.empty()) ||
                                 (err.field == "collision_time" && !axes.collision_time.empty());
              if (err.field == "seed" && swept) err.field = "seeds";
              else if (!swept) err.field = err.field.empty() ? "base" : "base." + err.field;
            }
            sim::merge_errors(child_errors, parsed.errors);
            continue;
          }
          const sim::Params params = sim::with_defaults(parsed.params);
          if (auto problem = check_limits(limits_, params)) return Reply::of(*problem);
          children.push_back(queued_job(params, now));
        }

  if (!child_errors.empty()) return Reply::of(validation_failed(child_errors));

  store::Sweep sweep;
  sweep.id = new_id();
  // The spec as understood, defaults filled in: what a reader needs to repeat it.
  json spec = {{"base", json::parse(children.front().params_json)}};
  for (const char* name : {"gamma", "seed", "restitution", "collision_time"}) spec["base"].erase(name);
  // With omega0 or (stiffness, damping) in base a child has no gamma or no
  // (restitution, collision_time) of its own: those axes are then absent.
  std::map<std::string, std::set<json>> values;
  for (const Job& child : children) {
    const json p = json::parse(child.params_json);
    for (const char* name : {"gamma", "seed", "restitution", "collision_time"})
      if (p.contains(name)) values[name].insert(p[name]);
  }
  for (const auto& [name, set] : values) spec[name == "seed" ? "seeds" : name] = json(set);
  // Only when asked for: a request without it keeps the spec (and the
  // idempotency fingerprint) it had before the choice existed.
  if (doc.contains("onset_method")) spec["onset_method"] = method;
  sweep.spec_json = spec.dump();
  sweep.idempotency_key = idempotency_key;
  sweep.request_fingerprint = sweep.spec_json;
  sweep.created_at_ms = now;

  if (!idempotency_key || !store_.get_sweep_by_key(*idempotency_key)) {
    const std::int64_t waiting = store_.queue_depth(), adding = std::int64_t(children.size());
    if (waiting + adding > limits_.max_queued) return Reply::of(queue_full(limits_, waiting, adding));
  }
  try {
    const store::CreateSweepOutcome out = store_.create_sweep(sweep, children);
    Reply r = Reply::ok(sweep_to_json(out.sweep, true), out.created ? 201 : 200);
    r.headers.emplace_back("Location", "/v1/sweeps/" + out.sweep.id);
    if (out.created && on_submit_)
      for (std::size_t i = 0; i < children.size() && i < 64; ++i) on_submit_();
    return r;
  } catch (const store::IdempotencyConflict&) {
    return Reply::of({422, "Idempotency key reused",
                      "the Idempotency-Key was used before with another sweep; use a new key for a new sweep"});
  }
}

json SweepService::sweep_to_json(const store::Sweep& sweep, bool with_curves) {
  const std::vector<Job> children = store_.sweep_children(sweep.id);
  std::map<std::string, int> by_state;
  for (const char* s : {"queued", "running", "succeeded", "failed", "cancelled"}) by_state[s] = 0;
  double fraction = 0;
  int finished = 0;
  for (const Job& j : children) {
    ++by_state[std::string(store::to_string(j.state))];
    fraction += store::is_terminal(j.state) ? 1.0 : j.progress;
    finished += store::is_terminal(j.state);
  }
  const std::string state = sweep_state(children, sweep.cancel_requested);
  const std::string base = "/v1/sweeps/" + sweep.id;
  json j = {{"id", sweep.id},
            {"state", state},
            {"created_at", rfc3339(sweep.created_at_ms)},
            {"cancel_requested", sweep.cancel_requested},
            {"spec", json::parse(sweep.spec_json)},
            {"progress",
             {{"fraction", children.empty() ? 1.0 : fraction / double(children.size())},
              {"jobs_total", children.size()},
              {"jobs_finished", finished},
              {"jobs_by_state", by_state}}},
            {"links", {{"self", base}, {"J_svg", base + "/J.svg"}, {"R_svg", base + "/R.svg"}}}};
  if (!with_curves) return j;
  json curves = json::array();
  for (const Curve& c : curves_of(children)) {
    json points = json::array();
    std::vector<sim::SweepPoint> onset_points;
    std::vector<sim::CorrectedPoint> corrected_points;
    for (const auto& [gamma, jobs] : c.by_gamma) {
      json ids = json::array();
      for (const Job* job : jobs) ids.push_back(job->id);
      const std::vector<double> J = results(jobs, "J"), J_se = results(jobs, "J_stderr"), R = results(jobs, "R"),
                                R_se = results(jobs, "R_stderr"), J2c = results(jobs, "J2_corrected"),
                                J2c_se = results(jobs, "J2_corrected_stderr"), Rc = results(jobs, "R_corrected");
      points.push_back({{"gamma", gamma},
                        {"J", stats_json(J, &J_se)},
                        {"J_corrected", corrected_json(J2c, J2c_se)},
                        {"J2_corrected", stats_json(J2c, &J2c_se)},
                        {"R", stats_json(R, &R_se)},
                        {"R_corrected", stats_json(Rc)},
                        {"jobs", ids}});
      points.back().update(order_json(jobs));
      onset_points.push_back({gamma, J});
      corrected_points.push_back({gamma, J2c, J2c_se});
    }
    json gamma_c = nullptr, methods = nullptr;
    if (state == "succeeded" && c.by_gamma.size() > 1) {
      methods = {
          {"hinge_J2_window", onset_json(sim::estimate_onset_windowed(corrected_points), "hinge_J2_window")},
          {"hinge_J2_corrected", onset_json(sim::estimate_onset_corrected(corrected_points), "hinge_J2_corrected")},
          {"hinge_J", onset_json(sim::estimate_onset(onset_points), "hinge_J")}};
      gamma_c = methods[spec_method(sweep)];
    }
    curves.push_back({{"restitution", c.restitution},
                      {"collision_time", c.collision_time},
                      {"points", points},
                      {"gamma_c", gamma_c},
                      {"gamma_c_methods", methods}});
  }
  j["curves"] = std::move(curves);
  return j;
}

Reply SweepService::get(const std::string& id) {
  const std::optional<store::Sweep> sweep = store_.get_sweep(id);
  if (!sweep) return Reply::of(not_found("no sweep with id " + id));
  return Reply::ok(sweep_to_json(*sweep, true));
}

std::optional<Problem> page_query(const ListQuery& q, std::int64_t& limit, std::optional<std::int64_t>& before) {
  limit = 20;
  if (q.limit) {
    const auto v = parse_int(*q.limit);
    if (!v || *v < 1 || *v > 100) return validation_failed({{"limit", "must be an integer from 1 to 100"}});
    limit = *v;
  }
  if (q.page_token) {
    before = parse_page_token(*q.page_token);
    if (!before) return validation_failed({{"page_token", "must be a next_page_token from an earlier page"}});
  }
  return std::nullopt;
}

Reply SweepService::list(const ListQuery& q) {
  std::int64_t limit = 0;
  std::optional<std::int64_t> before;
  if (auto problem = page_query(q, limit, before)) return Reply::of(*problem);
  const store::SweepPage page = store_.list_sweeps(limit, before);
  json sweeps = json::array();
  for (const store::Sweep& s : page.sweeps) sweeps.push_back(sweep_to_json(s, false));
  return Reply::ok(
      {{"sweeps", std::move(sweeps)},
       {"next_page_token", page.next_before_seq ? json(page_token(*page.next_before_seq)) : json(nullptr)}});
}

Reply SweepService::cancel(const std::string& id) {
  if (!store_.get_sweep(id)) return Reply::of(not_found("no sweep with id " + id));
  for (const std::string& running : store_.request_sweep_cancel(id, now_ms()))
    if (on_cancel_) on_cancel_(running);
  return get(id);
}

Reply SweepService::curve_svg(const std::string& id, const std::string& quantity) {
  Reply sweep = get(id);
  if (sweep.status != 200) return sweep;
  const json& s = sweep.body;
  if (s["curves"].empty()) return Reply::of(conflict("sweep " + id + " has no points"));
  // The first curve (one restitution and collision time); the others are in the JSON.
  const json& curve = s["curves"][0];
  CurvePicture pic;
  pic.x_label = "Γ = bω₀²/g";
  pic.y_label = quantity == "J" ? "J (cells per period)" : "R (cells)";
  pic.stderr_bars = true;
  pic.second_label = "J_corrected";
  // Error bars: the standard error of the seed mean (within-run and
  // between-seed, sim::seed_mean).
  for (const json& p : curve["points"])
    pic.points.push_back({p["gamma"], p[quantity]["mean"], p[quantity]["stderr"], p[quantity]["count"]});
  if (quantity == "J")
    for (const json& p : curve["points"])
      pic.second.push_back(
          {p["gamma"], p["J_corrected"]["mean"], p["J_corrected"]["stderr"], p["J_corrected"]["count"]});
  const json& gc = curve["gamma_c"];
  if (gc.is_object() && gc.value("found", false)) {
    pic.gamma_c = Critical{gc["value"], gc["p16"], gc["p84"]};
    pic.gamma_c_label = gc["method"];
    if (quantity == "J" && gc["method"] == "hinge_J") {
      const double g0 = pic.points.front().x, g1 = pic.points.back().x, gcv = gc["value"];
      const double j0 = gc["J0"], a = gc["slope"];
      pic.fit = {{g0, j0}, {gcv, j0}, {g1, j0 + a * (g1 - gcv)}};
    }
  }
  pic.title = std::string(quantity == "J" ? "J" : "R") + " against Γ (e = " + json(curve["restitution"]).dump() +
              ", t_col = " + json(curve["collision_time"]).dump() + ")";
  return {200, nullptr, {}, "image/svg+xml", api::curve_svg(pic)};
}

}  // namespace grainflow::api
