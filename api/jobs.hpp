#pragma once
// The job routes of the API, free of HTTP: each call takes what a request
// carries and returns what the response carries. server/ maps them onto
// cpp-httplib; tests can call them directly.

#include "api/json_codec.hpp"
#include "api/problem.hpp"
#include "sim/flow.hpp"
#include "sim/params.hpp"
#include "store/job_store.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace grainflow::api {

// What one job may ask for and how much may wait. Every limit is a setting
// of `grainflow serve`; a request beyond one is refused with the limit named.
struct Limits {
  int max_particles = 100'000;
  int max_periods = 100'000;  // periods_transient + periods_measure
  double max_work = 2e8;      // particles x periods
  // The fewest time steps the parameters imply (sim::Derived::min_steps),
  // alone and times particles: a tiny dt_max makes a period endless.
  double max_steps = 1e9;
  double max_particle_steps = 1e12;
  int max_snapshots = 1'000;         // per job
  double max_snapshot_values = 2e7;  // particles x 5 x snapshots (8 bytes each)
  std::int64_t max_queued = 1'000;   // jobs waiting; beyond: 503 with Retry-After
  int retry_after_seconds = 30;
};

// A response. With status >= 400 the body is a problem (problem_to_json
// without `instance`, which the HTTP layer adds from the request path).
struct Reply {
  int status = 200;
  nlohmann::json body;
  std::vector<std::pair<std::string, std::string>> headers;
  // A non-JSON body (an SVG picture) when content_type is set.
  std::string content_type{};
  std::string text{};
  // Or a body of content_type made piece by piece after the handler
  // returned (a trajectory of many frames): each call appends the next
  // piece to `out` and returns true while there is more; throwing ends the
  // response before its end, so the client sees it is incomplete.
  std::function<bool(std::string& out)> stream{};
  static Reply ok(nlohmann::json body, int status = 200) { return {status, std::move(body), {}}; }
  static Reply of(const Problem&);
};

struct ListQuery {
  std::optional<std::string> state, limit, page_token;  // as they came in the query string
};

// A job's, sweep's or error's id: 128 bits from the OS (getrandom(2)) as 32
// lowercase hex digits, unguessable and unique across every process and node
// that shares a database.
std::string new_id();
// A new queued job of params (defaults filled in), created at now: its id,
// its parameters as used (which are also its request fingerprint: equal
// requests, equal runs) and its length in periods.
store::Job queued_job(const sim::Params& params, std::int64_t now);
// A job or sweep beyond the limits, or nullopt.
std::optional<Problem> check_limits(const Limits&, const sim::Params&);
// `waiting` jobs are queued and a request would add `adding` more.
Problem queue_full(const Limits&, std::int64_t waiting, std::int64_t adding = 1);
Problem validation_failed(const std::vector<sim::FieldError>&);
// Page tokens are opaque to clients.
std::string page_token(std::int64_t before_seq);
std::optional<std::int64_t> parse_page_token(const std::string& token);
std::optional<std::int64_t> parse_int(const std::string& text);
bool valid_idempotency_key(const std::string& key);
// The checks every POST body goes through: the Idempotency-Key header, then
// JSON syntax (an empty body reads as {}). Fills doc, or says why not.
std::optional<Problem> parse_request(const std::string& body, const std::optional<std::string>& idempotency_key,
                                     nlohmann::json& doc);
// A job's parameters as its run uses them: the stored params_json through
// params_from_json, the one decoder, with the defaults filled in. Throws
// std::invalid_argument naming the first bad field when they no longer
// validate (the job runner fails the job with that message).
sim::Params job_params(const store::Job&);
// A succeeded job's flow field as the store keeps it, or nullopt when it is
// missing (flow_missing() is then the problem to answer).
std::optional<sim::FlowField> stored_flow(store::JobStore&, const std::string& id);
// Its per-cell errors and corrected J(Y); none for a run too short for error
// bars, or one finished before they existed.
std::optional<FlowErrors> stored_flow_errors(store::JobStore&, const std::string& id);
Problem flow_missing(const std::string& id);

class JobService {
 public:
  // on_submit wakes the workers; on_cancel stops a running job's simulation.
  JobService(store::JobStore&, Limits, std::function<void()> on_submit,
             std::function<void(const std::string&)> on_cancel);

  Reply create(const std::string& body, const std::optional<std::string>& idempotency_key);
  Reply get(const std::string& id);
  Reply list(const ListQuery&);
  Reply cancel(const std::string& id);
  Reply remove(const std::string& id);
  Reply result(const std::string& id);
  Reply flow(const std::string& id);
  Reply snapshots(const std::string& id);
  Reply snapshot(const std::string& id, const std::string& index);

  Reply flow_svg(const std::string& id);
  // color: "none" (default) or "psi6", the disks filled by their local
  // |psi_6,i| with a colour bar; any other value is a 400 on field color.
  Reply snapshot_svg(const std::string& id, const std::string& index, const std::optional<std::string>& color);

  // The finished job, or the problem why its data are not there (404, 409).
  std::pair<std::optional<store::Job>, std::optional<Reply>> finished(const std::string& id);

  // The job resource as the API shows it.
  static nlohmann::json job_to_json(const store::Job&);
  // Every run parameter with its type, default and help.
  static Reply params();

 private:
  store::JobStore& store_;
  Limits limits_;
  std::function<void()> on_submit_;
  std::function<void(const std::string&)> on_cancel_;
};

}  // namespace grainflow::api
