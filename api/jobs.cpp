#include "api/jobs.hpp"

#include "api/downloads.hpp"
#include "api/json_codec.hpp"
#include "api/svg.hpp"
#include "sim/run.hpp"
#include "store/clock.hpp"

#include <sys/random.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <cstdlib>
#include <set>
#include <stdexcept>
#include <system_error>

namespace grainflow::api {

using nlohmann::json;
using store::Job;
using store::JobState;
using store::now_ms;
using store::rfc3339;

Job queued_job(const sim::Params& params, std::int64_t now) {
  Job job;
  job.id = new_id();
  job.params_json = params_to_json(params).dump();
  job.request_fingerprint = job.params_json;
  job.periods_total = params.periods_transient + params.periods_measure;
  job.created_at_ms = now;
  return job;
}

std::string new_id() {
  std::array<unsigned char, 16> bytes{};
  for (std::size_t got = 0; got < bytes.size();) {
    const ssize_t n = getrandom(bytes.data() + got, bytes.size() - got, 0);
    if (n < 0 && errno != EINTR) throw std::system_error(errno, std::generic_category(), "getrandom");
    if (n > 0) got += std::size_t(n);
  }
  static constexpr char hex[] = "0123456789abcdef";
  std::string id;
  for (const unsigned char b : bytes) {
    id += hex[b >> 4];
    id += hex[b & 15];
  }
  return id;
}

std::optional<std::int64_t> parse_int(const std::string& text) {
  std::int64_t v = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || end != text.data() + text.size() || text.empty()) return std::nullopt;
  return v;
}

// Page tokens are opaque to clients: the sequence number of the last job
// shown, in hex behind a version letter.
std::string page_token(std::int64_t before_seq) {
  char buf[32];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, before_seq, 16);
  std::string token = "v";
  return token.append(buf, end);
}

std::optional<std::int64_t> parse_page_token(const std::string& token) {
  if (token.size() < 2 || token.size() > 17 || token[0] != 'v') return std::nullopt;
  std::int64_t v = 0;
  const auto [end, ec] = std::from_chars(token.data() + 1, token.data() + token.size(), v, 16);
  if (ec != std::errc() || end != token.data() + token.size() || v < 1) return std::nullopt;
  return v;
}

bool valid_idempotency_key(const std::string& key) {
  if (key.empty() || key.size() > 255) return false;
  for (unsigned char c : key)
    if (c < 0x21 || c > 0x7e) return false;
  return true;
}

namespace {

std::string links_base(const std::string& id) { return "/v1/jobs/" + id; }

}  // namespace

Problem validation_failed(const std::vector<sim::FieldError>& errors) {
  std::string detail = "the request is invalid: ";
  for (std::size_t i = 0; i < errors.size(); ++i)
    detail +=
        (i ? "; " : "") + (errors[i].field.empty() ? std::string("body") : errors[i].field) + " " + errors[i].message;
  return {400, "Validation failed", detail, field_errors_to_json(errors)};
}

namespace {

Problem limit_exceeded(const std::string& field, const std::string& detail) {
  return {400, "Limit exceeded", detail, json::array({{{"field", field}, {"message", detail}}})};
}

std::string state_text(JobState s) { return std::string(store::to_string(s)); }

}  // namespace

Reply Reply::of(const Problem& p) {
  Reply r{p.status, problem_to_json(p, ""), {}};
  r.body.erase("instance");
  if (p.retry_after) r.headers.emplace_back("Retry-After", std::to_string(*p.retry_after));
  return r;
}

JobService::JobService(store::JobStore& store, Limits limits, std::function<void()> on_submit,
                       std::function<void(const std::string&)> on_cancel)
    : store_(store), limits_(limits), on_submit_(std::move(on_submit)), on_cancel_(std::move(on_cancel)) {}

json JobService::job_to_json(const Job& job) {
  const std::string base = links_base(job.id);
  json j = {
      {"id", job.id},
      {"state", state_text(job.state)},
      {"params", json::parse(job.params_json)},
      {"progress",
       {{"fraction", job.progress}, {"periods_done", job.periods_done}, {"periods_total", job.periods_total}}},
      {"created_at", rfc3339(job.created_at_ms)},
      {"started_at", job.started_at_ms ? json(rfc3339(*job.started_at_ms)) : json(nullptr)},
      {"finished_at", job.finished_at_ms ? json(rfc3339(*job.finished_at_ms)) : json(nullptr)},
      {"attempts", job.attempts},
      {"cancel_requested", job.cancel_requested},
      {"links",
       {{"self", base}, {"result", base + "/result"}, {"flow", base + "/flow"}, {"snapshots", base + "/snapshots"}}}};
  j["sweep_id"] = job.sweep_id ? json(*job.sweep_id) : json(nullptr);
  j["onset_id"] = job.onset_id ? json(*job.onset_id) : json(nullptr);
  if (job.state == JobState::failed) j["error"] = job.error.value_or("");
  return j;
}

std::optional<Problem> parse_request(const std::string& body, const std::optional<std::string>& idempotency_key,
                                     json& doc) {
  if (idempotency_key && !valid_idempotency_key(*idempotency_key))
    return bad_request("the Idempotency-Key header must be 1 to 255 visible ASCII characters");
  // nlohmann's parser takes a NUL byte for the end of its input and would
  // ignore what follows; JSON text has none (RFC 8259).
  if (const std::size_t nul = body.find('\0'); nul != std::string::npos)
    return bad_request("the body is not valid JSON: a NUL byte at offset " + std::to_string(nul));
  // A key given twice in one object: which value would count is a guess
  // (RFC 8259 leaves it open), so the request is refused naming the key.
  std::vector<std::set<std::string>> keys;  // of each object being parsed
  std::optional<std::string> repeated;
  const json::parser_callback_t check_keys = [&](int, json::parse_event_t event, json& parsed) {
    if (event == json::parse_event_t::object_start) keys.emplace_back();
    else if (event == json::parse_event_t::object_end && !keys.empty()) keys.pop_back();
    else if (event == json::parse_event_t::key && !keys.back().insert(parsed.get<std::string>()).second && !repeated)
      repeated = parsed.get<std::string>();
    return true;
  };
  try {
    doc = json::parse(body.empty() ? "{}" : body, check_keys);
  } catch (const json::exception& e) {  // a syntax error, or a number beyond a double
    return bad_request(std::string("the body is not valid JSON: ") + e.what());
  }
  if (repeated)
    return Problem{400, "Validation failed", "the key " + json(*repeated).dump() + " appears twice in one object",
                   json::array({{{"field", *repeated}, {"message", "is given more than once"}}})};
  return std::nullopt;
}

Problem queue_full(const Limits& limits, std::int64_t waiting, std::int64_t adding) {
  const std::string what = adding == 1 ? "a job" : "these " + std::to_string(adding) + " jobs";
  Problem p{503, "Queue full",
            std::to_string(waiting) + " jobs are waiting and this server queues at most " +
                std::to_string(limits.max_queued) + "; " + what + " fit once " +
                std::to_string(waiting + adding - limits.max_queued) + " of them have started; retry later"};
  p.retry_after = limits.retry_after_seconds;
  return p;
}

std::optional<Problem> check_limits(const Limits& limits, const sim::Params& p) {
  const double periods = double(p.periods_transient) + p.periods_measure;
  if (p.particles > limits.max_particles)
    return limit_exceeded("particles", "particles must be at most " + std::to_string(limits.max_particles) +
                                           " on this server, got " + std::to_string(p.particles));
  if (periods > limits.max_periods)
    return limit_exceeded("periods_measure", "periods_transient + periods_measure must be at most " +
                                                 std::to_string(limits.max_periods) + ", got " +
                                                 std::to_string(std::int64_t(periods)));
  if (p.particles * periods > limits.max_work)
    return limit_exceeded("particles",
                          "the work of one job, particles x (periods_transient + periods_measure), "
                          "must be at most " +
                              json(limits.max_work).dump() + ", got " + json(p.particles * periods).dump());
  const double steps = sim::derive(p).min_steps;
  const auto steps_text = [&] {
    return "these parameters take at least " + json(steps).dump() +
           " time steps, (settle_time_max + (periods_transient + periods_measure + 3/4) T) / dt_max";
  };
  if (!(steps <= limits.max_steps))
    return limit_exceeded("dt_max", steps_text() + "; this server runs at most " + json(limits.max_steps).dump() +
                                        " per job: raise dt_max or run fewer periods");
  if (!(p.particles * steps <= limits.max_particle_steps))
    return limit_exceeded("dt_max", steps_text() + ", times " + std::to_string(p.particles) +
                                        " particles; this server runs at most " +
                                        json(limits.max_particle_steps).dump() +
                                        " particle-steps per job: raise dt_max, or run fewer particles or periods");
  const int snapshots = sim::snapshot_count(p);
  if (snapshots > limits.max_snapshots)
    return limit_exceeded("snapshot_every", "a job may take at most " + std::to_string(limits.max_snapshots) +
                                                " snapshots; these parameters take " + std::to_string(snapshots) +
                                                ": raise snapshot_every");
  if (double(store::snapshot_columns) * p.particles * snapshots > limits.max_snapshot_values)
    return limit_exceeded(
        "snapshot_every",
        "the snapshots of a job may hold at most " + json(limits.max_snapshot_values).dump() + " values (" +
            std::to_string(store::snapshot_columns) + " per particle each); these parameters take " +
            json(double(store::snapshot_columns) * p.particles * snapshots).dump() + ": raise snapshot_every");
  return std::nullopt;
}

Reply JobService::create(const std::string& body, const std::optional<std::string>& idempotency_key) {
  json doc;
  if (auto problem = parse_request(body, idempotency_key, doc)) return Reply::of(*problem);
  ParsedParams parsed = params_from_json(doc);
  if (!parsed.errors.empty()) return Reply::of(validation_failed(parsed.errors));
  const sim::Params params = sim::with_defaults(parsed.params);
  if (auto p = check_limits(limits_, params)) return Reply::of(*p);

  if (!idempotency_key || !store_.get_job_by_key(*idempotency_key)) {
    if (const std::int64_t waiting = store_.queue_depth(); waiting >= limits_.max_queued)
      return Reply::of(queue_full(limits_, waiting));
  }

  Job job = queued_job(params, now_ms());
  job.idempotency_key = idempotency_key;
  try {
    const store::CreateOutcome out = store_.create_job(job);
    Reply r = Reply::ok(job_to_json(out.job), out.created ? 201 : 200);
    r.headers.emplace_back("Location", links_base(out.job.id));
    if (out.created && on_submit_) on_submit_();
    return r;
  } catch (const store::IdempotencyConflict&) {
    return Reply::of({422, "Idempotency key reused",
                      "the Idempotency-Key was used before with other parameters; use a new key for a new run"});
  }
}

Reply JobService::get(const std::string& id) {
  const std::optional<Job> job = store_.get_job(id);
  if (!job) return Reply::of(not_found("no job with id " + id));
  return Reply::ok(job_to_json(*job));
}

Reply JobService::list(const ListQuery& q) {
  std::optional<JobState> state;
  if (q.state) {
    state = store::parse_job_state(*q.state);
    if (!state)
      return Reply::of({400, "Validation failed", "state must be one of queued, running, succeeded, failed, cancelled",
                        json::array({{{"field", "state"},
                                      {"message",
                                       "must be one of queued, running, succeeded, "
                                       "failed, cancelled"}}})});
  }
  std::int64_t limit = 20;
  if (q.limit) {
    const auto v = parse_int(*q.limit);
    if (!v || *v < 1 || *v > 100)
      return Reply::of({400, "Validation failed", "limit must be an integer from 1 to 100",
                        json::array({{{"field", "limit"}, {"message", "must be an integer from 1 to 100"}}})});
    limit = *v;
  }
  std::optional<std::int64_t> before;
  if (q.page_token) {
    before = parse_page_token(*q.page_token);
    if (!before)
      return Reply::of({400, "Validation failed", "page_token is not one this server gave out",
                        json::array({{{"field", "page_token"},
                                      {"message",
                                       "must be a next_page_token from an "
                                       "earlier page"}}})});
  }
  const store::JobPage page = store_.list_jobs(state, limit, before);
  json jobs = json::array();
  for (const Job& job : page.jobs) jobs.push_back(job_to_json(job));
  json body = {{"jobs", std::move(jobs)}};
  body["next_page_token"] = page.next_before_seq ? json(page_token(*page.next_before_seq)) : json(nullptr);
  return Reply::ok(std::move(body));
}

Reply JobService::cancel(const std::string& id) {
  const std::optional<Job> before = store_.get_job(id);
  if (!before) return Reply::of(not_found("no job with id " + id));
  if (before->state == JobState::succeeded || before->state == JobState::failed)
    return Reply::of(conflict("job " + id + " has " + state_text(before->state) +
                              "; only a queued or running job can be cancelled"));
  const std::optional<Job> after = store_.request_cancel(id, now_ms());
  if (!after) return Reply::of(not_found("no job with id " + id));
  if (after->state == JobState::running && on_cancel_) on_cancel_(id);
  return Reply::ok(job_to_json(*after));
}

Reply JobService::remove(const std::string& id) {
  const std::optional<Job> job = store_.get_job(id);
  if (!job) return Reply::of(not_found("no job with id " + id));
  if (!store::is_terminal(job->state))
    return Reply::of(conflict("job " + id + " is " + state_text(job->state) + "; cancel it first (POST /v1/jobs/" + id +
                              ":cancel), then delete it"));
  if (!store_.delete_job(id)) return Reply::of(not_found("no job with id " + id));
  return Reply{204, nullptr, {}};
}

std::pair<std::optional<Job>, std::optional<Reply>> JobService::finished(const std::string& id) {
  std::optional<Job> job = store_.get_job(id);
  if (!job) return {std::nullopt, Reply::of(not_found("no job with id " + id))};
  if (job->state == JobState::succeeded) return {std::move(job), std::nullopt};
  std::string detail = "job " + id + " is " + state_text(job->state);
  if (job->state == JobState::queued || job->state == JobState::running)
    detail += "; its results exist once it has succeeded";
  else if (job->state == JobState::failed) detail += ": " + job->error.value_or("") + "; it has no results";
  else detail += "; it has no results";
  return {std::nullopt, Reply::of(conflict(detail))};
}

Reply JobService::result(const std::string& id) {
  auto [job, problem] = finished(id);
  if (problem) return *problem;
  json body = json::parse(job->result_json.value_or("{}"));
  body["id"] = id;
  return Reply::ok(std::move(body));
}

std::optional<sim::FlowField> stored_flow(store::JobStore& store, const std::string& id) {
  const auto jx = store.get_array(id, "flow_jx");
  const auto jy = store.get_array(id, "flow_jy");
  if (!jx || !jy || jx->shape.size() != 2) return std::nullopt;
  sim::FlowField f;
  f.rows = int(jx->shape[0]);
  f.columns = int(jx->shape[1]);
  f.jx = jx->data;
  f.jy = jy->data;
  return f;
}

std::optional<FlowErrors> stored_flow_errors(store::JobStore& store, const std::string& id) {
  const auto sx = store.get_array(id, "flow_jx_stderr"), sy = store.get_array(id, "flow_jy_stderr"),
             rc = store.get_array(id, "row_flow_corrected");
  if (!sx || !sy || !rc) return std::nullopt;
  return FlowErrors{sx->data, sy->data, rc->data};
}

sim::Params job_params(const Job& job) {
  const ParsedParams parsed = params_from_json(json::parse(job.params_json));
  if (!parsed.errors.empty())
    throw std::invalid_argument("stored parameters are invalid: " + parsed.errors[0].field + " " +
                                parsed.errors[0].message);
  return sim::with_defaults(parsed.params);
}

Problem flow_missing(const std::string& id) {
  return {500, "Internal error", "the flow field of job " + id + " is missing from the store"};
}

Reply JobService::flow(const std::string& id) {
  auto [job, problem] = finished(id);
  if (problem) return *problem;
  const std::optional<sim::FlowField> stored = stored_flow(store_, id);
  const auto rows = store_.get_array(id, "row_flow");
  if (!stored || !rows) return Reply::of(flow_missing(id));
  const sim::FlowField& f = *stored;
  const std::optional<FlowErrors> errors = stored_flow_errors(store_, id);
  json body = flow_to_json(f, rows->data, job_params(*job).diameter, errors ? &*errors : nullptr);
  const json result = json::parse(job->result_json.value_or("{}"));
  body["id"] = id;
  body["Ybar"] = result.value("Ybar", 0);
  body["J"] = result.value("J", 0.0);
  return Reply::ok(std::move(body));
}

Reply JobService::snapshots(const std::string& id) {
  if (!store_.get_job(id)) return Reply::of(not_found("no job with id " + id));
  json list = json::array();
  for (const store::SnapshotMeta& m : store_.list_snapshots(id))
    list.push_back({{"index", m.index},
                    {"period", m.period},
                    {"time", m.time},
                    {"bottom_y", m.bottom_y},
                    {"particles", m.particles},
                    {"kind", m.kind},
                    {"href", links_base(id) + "/snapshots/" + std::to_string(m.index)}});
  return Reply::ok({{"id", id}, {"snapshots", std::move(list)}});
}

Reply JobService::snapshot(const std::string& id, const std::string& index_text) {
  const auto index = parse_int(index_text);
  if (!index || *index < 0)
    return Reply::of({400, "Validation failed", "the snapshot index must be an integer >= 0, got " + index_text,
                      json::array({{{"field", "n"}, {"message", "must be an integer >= 0"}}})});
  const std::optional<Job> job = store_.get_job(id);
  if (!job) return Reply::of(not_found("no job with id " + id));
  const std::optional<store::Snapshot> s = store_.get_snapshot(id, *index);
  if (!s) return Reply::of(not_found("job " + id + " has no snapshot " + std::to_string(*index)));
  json body = snapshot_to_json(to_sim(*s, job_params(*job)));
  body["id"] = id;
  body["particles"] = s->meta.particles;
  body["kind"] = s->meta.kind;
  return Reply::ok(std::move(body));
}

Reply JobService::params() {
  json list = json::array();
  for (const sim::ParamInfo& info : sim::param_table()) list.push_back(param_to_json(info));
  return Reply::ok({{"params", std::move(list)}});
}

Reply JobService::flow_svg(const std::string& id) {
  Reply flow = this->flow(id);
  if (flow.status != 200) return flow;
  const json& f = flow.body;
  FlowPicture pic;
  pic.columns = f["columns"];
  pic.rows = f["rows"];
  pic.cell_size = f["cell_size"];
  pic.Ybar = f["Ybar"];
  const std::optional<Job> job = store_.get_job(id);
  if (!job) return Reply::of(not_found("no job with id " + id));
  const sim::Params params = job_params(*job);
  pic.width = params.width;
  for (const json& cell : f["cells"]) {
    const double jx = cell["jx"], jy = cell["jy"];
    if (jx != 0 || jy != 0) pic.cells.push_back({cell["X"], cell["Y"], jx, jy, cell.value("significant", true)});
  }
  pic.title = "Flow field J(X,Y), job " + id + ", Gamma = " + json(sim::derive(params).Gamma).dump();
  return {200, nullptr, {}, "image/svg+xml", api::flow_svg(pic)};
}

Reply JobService::snapshot_svg(const std::string& id, const std::string& index,
                               const std::optional<std::string>& color) {
  const bool by_psi6 = color && *color == "psi6";
  if (color && !by_psi6 && *color != "none") return Reply::of(validation_failed({{"color", "must be none or psi6"}}));
  Reply snap = snapshot(id, index);
  if (snap.status != 200) return snap;
  const json& s = snap.body;
  const std::optional<Job> job = store_.get_job(id);
  if (!job) return Reply::of(not_found("no job with id " + id));
  const sim::Params params = job_params(*job);
  SnapshotPicture pic;
  pic.width = params.width;
  pic.diameter = params.diameter;
  pic.bottom_y = s["bottom_y"];
  pic.x = s["x"].get<std::vector<double>>();
  pic.y = s["y"].get<std::vector<double>>();
  pic.radius = s["radius"].get<std::vector<double>>();
  if (by_psi6) pic.psi6 = s["psi6_local"].get<std::vector<double>>();
  // Frames of one job line up: the range covers the bed's height above the lowest bottom.
  pic.y_range =
      Range{-params.amplitude - pic.diameter, *std::max_element(pic.y.begin(), pic.y.end()) + 4 * pic.diameter};
  const int period = s["period"];
  pic.title = period < 0 ? "Job " + id + ": the settled bed"
                         : "Job " + id + ": period " + std::to_string(period) + ", t = " + json(s["time"]).dump();
  if (by_psi6) {
    char buf[32];
    const auto end = std::to_chars(buf, buf + sizeof buf, s["psi6"].get<double>(), std::chars_format::fixed, 3).ptr;
    pic.title += ", mean |psi6| = " + std::string(buf, end);
  }
  return {200, nullptr, {}, "image/svg+xml", api::snapshot_svg(pic)};
}

}  // namespace grainflow::api
