#include "api/downloads.hpp"

#include "api/json_codec.hpp"
#include "sim/onset.hpp"
#include "store/clock.hpp"

#include <algorithm>
#include <cstdlib>
#include <map>
#include <memory>
#include <stdexcept>

namespace grainflow::api {

using nlohmann::json;
using store::Job;
using store::JobState;
using store::rfc3339;

store::Snapshot to_store(const sim::Snapshot& s, const sim::Params& params) {
  const std::size_t n = s.x.size();
  const bool sized = s.radius.size() == n;
  store::Snapshot out{{s.index, s.period, s.time, s.bottom_y, std::int64_t(n), s.period < 0 ? "settled" : "sample"},
                      {{std::int64_t(n), store::snapshot_columns}, std::vector<double>(store::snapshot_columns * n)}};
  for (std::size_t i = 0; i < n; ++i) {
    double* row = &out.state.data[store::snapshot_columns * i];
    row[0] = s.x[i];
    row[1] = s.y[i];
    row[2] = s.vx[i];
    row[3] = s.vy[i];
    row[4] = sized ? s.radius[i] : params.diameter / 2;
  }
  return out;
}

sim::Snapshot to_sim(const store::Snapshot& s, const sim::Params& params) {
  const std::size_t n = std::size_t(s.meta.particles);
  const std::size_t columns = s.state.shape.size() == 2 ? std::size_t(s.state.shape[1]) : 0;
  if (columns < 4 || s.state.data.size() != columns * n)
    throw std::runtime_error("snapshot " + std::to_string(s.meta.index) + " is not particles x 4 or x 5");
  sim::Snapshot out{int(s.meta.index), int(s.meta.period), s.meta.time, s.meta.bottom_y, {}, {}, {}, {}, {}, 0, 0, {}};
  // A row stored before the sizes were has no radius column: with_sizes_and_order gives it d/2, the size every
  // disk had then.
  std::vector<double>* fields[] = {&out.x, &out.y, &out.vx, &out.vy, &out.radius};
  for (std::size_t c = 0; c < std::min<std::size_t>(columns, 5); ++c) {
    fields[c]->resize(n);
    for (std::size_t i = 0; i < n; ++i) (*fields[c])[i] = s.state.data[columns * i + c];
  }
  return with_sizes_and_order(std::move(out), params);
}

namespace {

Reply file(const Writer& w, std::string body, const std::string& filename) {
  Reply r{200,
          nullptr,
          {{"Content-Disposition", "attachment; filename=\"" + filename + "\""}},
          std::string(w.media_type()),
          std::move(body)};
  return r;
}

Reply unknown_format(std::string_view suffix) {
  return Reply::of(not_found("no format ." + std::string(suffix) + " for this resource"));
}

double q_value(std::string_view range) {
  const std::size_t q = range.find(";q=");
  return q == std::string_view::npos ? 1.0 : std::strtod(std::string(range.substr(q + 3)).c_str(), nullptr);
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

Cell cell_of(const std::optional<sim::ParamValue>& v) {
  if (!v) return std::monostate{};
  return std::visit([](const auto& x) { return Cell{x}; }, *v);
}

Cell result_cell(const std::optional<std::string>& result_json, const char* key) {
  if (!result_json) return std::monostate{};
  const json r = json::parse(*result_json);
  if (!r.contains(key) || !r[key].is_number()) return std::monostate{};
  if (r[key].is_number_integer()) return r[key].get<std::int64_t>();
  return r[key].get<double>();
}

Cell optional_time(const std::optional<std::int64_t>& ms) {
  if (!ms) return std::monostate{};
  return rfc3339(*ms);
}

}  // namespace

bool accepts_csv(std::string_view accept) {
  double csv = 0, json_q = 0;
  bool csv_listed = false;
  while (!accept.empty()) {
    const std::size_t comma = accept.find(',');
    std::string_view range = trim(accept.substr(0, comma));
    accept = comma == std::string_view::npos ? std::string_view{} : accept.substr(comma + 1);
    std::string lowered(range);
    for (char& c : lowered) c = char(std::tolower(static_cast<unsigned char>(c)));
    lowered.erase(std::remove(lowered.begin(), lowered.end(), ' '), lowered.end());
    const std::string type = lowered.substr(0, lowered.find(';'));
    const double q = q_value(lowered);
    if (type == "text/csv") {
      csv = std::max(csv, q);
      csv_listed = true;
    } else if (type == "application/json" || type == "application/*" || type == "*/*") {
      json_q = std::max(json_q, q);
    }
  }
  return csv_listed && csv > 0 && csv >= json_q;
}

Downloads::Downloads(store::JobStore& store, JobService& jobs) : store_(store), jobs_(jobs) {}

Reply Downloads::snapshot(const std::string& id, const std::string& index_text, std::string_view suffix) {
  const Writer* w = find_writer(suffix);
  if (!w || !w->holds_particles()) return unknown_format(suffix);
  const auto index = parse_int(index_text);
  if (!index || *index < 0)
    return Reply::of({400, "Validation failed", "the snapshot index must be an integer >= 0, got " + index_text,
                      json::array({{{"field", "n"}, {"message", "must be an integer >= 0"}}})});
  const std::optional<Job> job = store_.get_job(id);
  if (!job) return Reply::of(not_found("no job with id " + id));
  const std::optional<store::Snapshot> s = store_.get_snapshot(id, *index);
  if (!s) return Reply::of(not_found("job " + id + " has no snapshot " + std::to_string(*index)));
  const sim::Params params = job_params(*job);
  const sim::Snapshot snap = to_sim(*s, params);
  std::string body;
  w->particles(body, {params, snap});
  return file(*w, std::move(body), id + "-snapshot-" + std::to_string(*index) + "." + std::string(suffix));
}

Reply Downloads::trajectory(const std::string& id) {
  const Writer& w = *find_writer("dump");
  const std::optional<Job> job = store_.get_job(id);
  if (!job) return Reply::of(not_found("no job with id " + id));
  // The frames there now; a running job's later snapshots are not waited for.
  struct Frames {
    sim::Params params;
    std::vector<std::int64_t> indices;
    std::size_t next = 0;
  };
  auto frames = std::make_shared<Frames>(Frames{job_params(*job), {}, 0});
  for (const store::SnapshotMeta& m : store_.list_snapshots(id)) frames->indices.push_back(m.index);
  Reply r = file(w, "", id + "-trajectory.dump");
  store::JobStore& store = store_;
  r.stream = [frames, &store, &w, id](std::string& out) {
    if (frames->next == frames->indices.size()) return false;
    const std::int64_t index = frames->indices[frames->next++];
    const std::optional<store::Snapshot> s = store.get_snapshot(id, index);
    if (!s) throw std::runtime_error("snapshot " + std::to_string(index) + " of job " + id + " went away");
    const sim::Snapshot snap = to_sim(*s, frames->params);
    w.particles(out, {frames->params, snap});
    return frames->next < frames->indices.size();
  };
  return r;
}

Reply Downloads::flow(const std::string& id, std::string_view suffix) {
  const Writer* w = find_writer(suffix);
  if (!w || !w->holds_flow()) return unknown_format(suffix);
  auto [job, problem] = jobs_.finished(id);
  if (problem) return *problem;
  const std::optional<sim::FlowField> f = stored_flow(store_, id);
  if (!f) return Reply::of(flow_missing(id));
  const sim::Params params = job_params(*job);
  const std::optional<FlowErrors> errors = stored_flow_errors(store_, id);
  std::string body;
  w->flow(body, {params, *f, errors ? &*errors : nullptr});
  return file(*w, std::move(body), id + "-flow." + std::string(suffix));
}

Reply Downloads::sweep_table(const std::string& id) {
  if (!store_.get_sweep(id)) return Reply::of(not_found("no sweep with id " + id));
  const std::vector<Job> children = store_.sweep_children(id);
  std::vector<sim::Params> params;
  for (const Job& j : children) params.push_back(job_params(j));

  // The parameters that differ between children, seed apart: a point is
  // one combination of them.
  std::vector<std::string> varying;
  for (const sim::ParamInfo& info : sim::param_table()) {
    if (std::string_view(info.name) == "seed") continue;
    for (const sim::Params& p : params)
      if (sim::value_of(p, info.name) != sim::value_of(params.front(), info.name)) {
        varying.emplace_back(info.name);
        break;
      }
  }
  const auto point_of = [&](const sim::Params& p) {
    std::vector<Cell> cells;
    for (const std::string& name : varying) cells.push_back(cell_of(sim::value_of(p, name)));
    return cells;
  };
  std::vector<std::vector<Cell>> points;
  std::map<std::vector<Cell>, std::vector<std::size_t>> members;
  for (std::size_t i = 0; i < children.size(); ++i) {
    std::vector<Cell> key = point_of(params[i]);
    if (!members.count(key)) points.push_back(key);
    members[key].push_back(i);
  }

  Table t;
  t.columns.push_back("kind");
  t.columns.insert(t.columns.end(), varying.begin(), varying.end());
  for (const char* c :
       {"seed", "job_id", "state", "J", "R", "J_std", "R_std", "count", "psi6_settled", "psi6_settled_std"})
    t.columns.emplace_back(c);
  for (const std::vector<Cell>& point : points) {
    sim::SweepPoint J, R, psi6;
    for (std::size_t i : members[point]) {
      const Job& job = children[i];
      std::vector<Cell> row{std::string("run")};
      row.insert(row.end(), point.begin(), point.end());
      row.push_back(cell_of(sim::value_of(params[i], "seed")));
      row.push_back(job.id);
      row.push_back(std::string(store::to_string(job.state)));
      const Cell j = result_cell(job.result_json, "J"), r = result_cell(job.result_json, "R"),
                 q = result_cell(job.result_json, "psi6_settled");
      row.push_back(j);
      row.push_back(r);
      row.insert(row.end(), {std::monostate{}, std::monostate{}, std::monostate{}, q, std::monostate{}});
      t.rows.push_back(std::move(row));
      if (std::holds_alternative<double>(j)) J.values.push_back(std::get<double>(j));
      if (std::holds_alternative<double>(r)) R.values.push_back(std::get<double>(r));
      if (std::holds_alternative<double>(q)) psi6.values.push_back(std::get<double>(q));
    }
    const sim::PointStats j = sim::aggregate(J), r = sim::aggregate(R), q = sim::aggregate(psi6);
    std::vector<Cell> row{std::string("mean")};
    row.insert(row.end(), point.begin(), point.end());
    row.insert(row.end(), {std::monostate{}, std::monostate{}, std::monostate{}, j.mean, r.mean, j.std, r.std,
                           std::int64_t(j.count), q.mean, q.std});
    t.rows.push_back(std::move(row));
  }
  std::string body;
  find_writer("csv")->table(body, t);
  return file(*find_writer("csv"), std::move(body), id + "-table.csv");
}

Reply Downloads::jobs_table(const std::optional<std::string>& state_text) {
  std::optional<JobState> state;
  if (state_text) {
    state = store::parse_job_state(*state_text);
    if (!state)
      return Reply::of(validation_failed({{"state", "must be one of queued, running, succeeded, failed, cancelled"}}));
  }
  std::vector<Job> jobs;
  std::optional<std::int64_t> before;
  do {
    store::JobPage page = store_.list_jobs(state, 100, before);
    std::move(page.jobs.begin(), page.jobs.end(), std::back_inserter(jobs));
    before = page.next_before_seq;
  } while (before);
  std::vector<sim::Params> params;
  for (const Job& j : jobs) params.push_back(job_params(j));

  Table t;
  for (const char* c : {"id", "state", "created_at", "finished_at", "sweep_id", "onset_id"}) t.columns.emplace_back(c);
  std::vector<std::string> names;  // the parameters any job has
  for (const sim::ParamInfo& info : sim::param_table())
    if (std::any_of(params.begin(), params.end(),
                    [&](const sim::Params& p) { return sim::value_of(p, info.name).has_value(); }))
      names.emplace_back(info.name);
  t.columns.insert(t.columns.end(), names.begin(), names.end());
  const char* results[] = {"J", "R", "Ybar", "surface_height", "psi6_settled", "psi6_mean"};
  t.columns.insert(t.columns.end(), std::begin(results), std::end(results));
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    const Job& job = jobs[i];
    std::vector<Cell> row{job.id,
                          std::string(store::to_string(job.state)),
                          rfc3339(job.created_at_ms),
                          optional_time(job.finished_at_ms),
                          job.sweep_id ? Cell{*job.sweep_id} : Cell{},
                          job.onset_id ? Cell{*job.onset_id} : Cell{}};
    for (const std::string& name : names) row.push_back(cell_of(sim::value_of(params[i], name)));
    for (const char* key : results) row.push_back(result_cell(job.result_json, key));
    t.rows.push_back(std::move(row));
  }
  std::string body;
  find_writer("csv")->table(body, t);
  return file(*find_writer("csv"), std::move(body), "jobs.csv");
}

}  // namespace grainflow::api
