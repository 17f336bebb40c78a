// The job API over HTTP against the real server on a loopback port.

#include "support.hpp"  // Eigen before httplib: its resolv.h defines _res, an Eigen parameter name
#include "service_fixture.hpp"
#include "svg_arrows.hpp"

#include "api/json_codec.hpp"
#include "sim/run.hpp"

#include <doctest/doctest.h>

#include <array>
#include <set>

using namespace grainflow;
using nlohmann::json;
using test::body_of;
using test::error_fields;
using test::post_json;
using test::wait_for;

namespace {

const std::string short_run = R"({"periods_transient": 2, "periods_measure": 4, "snapshot_every": 2, "seed": 3})";
// About 100 s of simulation: long enough to be caught running.
const std::string long_run = R"({"periods_transient": 10, "periods_measure": 20000, "snapshot_every": 0})";

std::string submit(httplib::Client& c, const std::string& body) {
  const auto r = post_json(c, "/v1/jobs", body);
  REQUIRE(r);
  REQUIRE(r->status == 201);
  return body_of(r)["id"];
}

void check_problem(const httplib::Result& r, int status, const std::string& path) {
  REQUIRE(r);
  CHECK(r->status == status);
  CHECK(r->get_header_value("Content-Type") == "application/problem+json");
  const json p = json::parse(r->body);
  CHECK(p["status"] == status);
  CHECK(p["type"].get<std::string>().starts_with("https://grainflow.dev/problems/"));
  CHECK(!p["title"].get<std::string>().empty());
  CHECK(!p["detail"].get<std::string>().empty());
  CHECK(p["instance"] == path);
}

}  // namespace

TEST_CASE("a submitted run is queued, runs, and serves its result, flow field and snapshots") {
  test::TempDir dir;
  test::Service service(dir.file("jobs.db"));
  auto c = service.client();

  const auto created = post_json(c, "/v1/jobs", short_run);
  REQUIRE(created);
  CHECK(created->status == 201);
  const json job = body_of(created);
  const std::string id = job["id"];
  CHECK(created->get_header_value("Location") == "/v1/jobs/" + id);
  CHECK(job["params"]["periods_measure"] == 4);
  CHECK(job["params"]["gamma"] == 1.44);  // defaults filled in
  CHECK(job["params"]["restitution"] == 0.9);
  CHECK(job["progress"]["periods_total"] == 6);
  CHECK(job["links"]["result"] == "/v1/jobs/" + id + "/result");

  const json done = wait_for(c, id, {"succeeded", "failed"});
  REQUIRE(done["state"] == "succeeded");
  CHECK(done["progress"]["fraction"] == 1.0);
  CHECK(done["started_at"].is_string());
  CHECK(done["finished_at"].get<std::string>().ends_with("Z"));

  const json result = body_of(c.Get(("/v1/jobs/" + id + "/result").c_str()));
  for (const char* key : {"J", "R", "Ybar", "surface_height", "derived", "steps", "sim_time", "wall_seconds"})
    CHECK_MESSAGE(result.contains(key), key);
  CHECK(std::abs(result["derived"]["k"].get<double>() - 494.04) <= 0.5e-2);  // docs/model.md's k, to its 2 decimals
  CHECK(result["Ybar"] == 7);

  const json flow = body_of(c.Get(("/v1/jobs/" + id + "/flow").c_str()));
  CHECK(flow["cell_size"] == 2.0);
  CHECK(flow["columns"] == 13);
  CHECK(flow["cells"].size() == flow["columns"].get<std::size_t>() * flow["rows"].get<std::size_t>());
  CHECK(flow["row_flow"].size() == flow["rows"].get<std::size_t>());
  // J = sqrt(sum |J(X,Y)|^2) from the served cells reproduces the result's J.
  double sum = 0;
  for (const json& cell : flow["cells"])
    sum += std::pow(cell["jx"].get<double>(), 2) + std::pow(cell["jy"].get<double>(), 2);
  // The same squares summed in the same order as sim::total_flow: rounding only.
  CHECK(std::sqrt(sum) == test::relative(result["J"].get<double>(), 1e-12));

  // The settled state, then samples n = 0, 2, 4, 6.
  const json list = body_of(c.Get(("/v1/jobs/" + id + "/snapshots").c_str()));
  REQUIRE(list["snapshots"].size() == 5);
  CHECK(list["snapshots"][0]["kind"] == "settled");
  CHECK(list["snapshots"][2]["period"] == 2);
  const json snap = body_of(c.Get(("/v1/jobs/" + id + "/snapshots/2").c_str()));
  CHECK(snap["particles"] == 100);
  CHECK(snap["x"].size() == 100);
  CHECK(snap["vy"].size() == 100);
  // Sampled at 3T/4, where b cos(omega0 t) is 0 up to the rounding of t ~ 30: 1e-14.
  CHECK(std::abs(snap["bottom_y"].get<double>()) < 1e-12);
}

TEST_CASE("a job reports its bed's psi_6, and a snapshot each disk's radius and psi_6, drawn coloured on request") {
  test::TempDir dir;
  test::Service service(dir.file("jobs.db"));
  auto c = service.client();
  const std::string id = body_of(post_json(c, "/v1/jobs", short_run))["id"];
  REQUIRE(wait_for(c, id, {"succeeded", "failed"})["state"] == "succeeded");

  const json result = body_of(c.Get(("/v1/jobs/" + id + "/result").c_str()));
  for (const char* key : {"psi6_settled", "psi6_global_settled", "psi6_mean"}) {
    CAPTURE(key);
    REQUIRE(result[key].is_number());
    CHECK(result[key].get<double>() >= 0);
    CHECK(result[key].get<double>() <= 1 + 1e-15);  // |psi_6,i| of an ordered disk may round to 1 + 2^-52
  }
  CHECK(result["psi6_stderr"].is_null());  // 4 measured samples, fewer than the 16 blocking needs

  const json settled = body_of(c.Get(("/v1/jobs/" + id + "/snapshots/0").c_str()));
  REQUIRE(settled["radius"].size() == 100);
  for (const json& r : settled["radius"]) CHECK(r == 1.0);  // d/2 of the default d = 2
  REQUIRE(settled["psi6_local"].size() == 100);
  double sum = 0;
  for (const json& q : settled["psi6_local"]) sum += q.get<double>();
  CHECK(settled["psi6"].get<double>() == test::relative(sum / 100, 1e-12));
  // Recomputed from the stored x, y, radius: the same bond_order of the same doubles as the run's.
  CHECK(settled["psi6"].get<double>() == test::relative(result["psi6_settled"].get<double>(), 1e-12));
  CHECK(settled["psi6_global"].get<double>() == test::relative(result["psi6_global_settled"].get<double>(), 1e-12));

  const auto plain = c.Get(("/v1/jobs/" + id + "/snapshots/0.svg").c_str());
  const auto coloured = c.Get(("/v1/jobs/" + id + "/snapshots/0.svg?color=psi6").c_str());
  REQUIRE(plain);
  REQUIRE(coloured);
  CHECK(plain->status == 200);
  CHECK(coloured->status == 200);
  CHECK(plain->body.find("colorbar") == std::string::npos);
  CHECK(coloured->body.find("class=\"colorbar\"") != std::string::npos);
  const auto bad = c.Get(("/v1/jobs/" + id + "/snapshots/0.svg?color=rainbow").c_str());
  REQUIRE(bad);
  CHECK(bad->status == 400);
  CHECK(error_fields(bad) == std::set<std::string>{"color"});
}

TEST_CASE("ids are 32 lowercase hex digits carrying 128 random bits") {
  // Over 1,000 ids each bit is set about 500 times (binomial, sd 15.8); the
  // bounds 400-600 are 6.3 sd, missed by chance with probability ~4e-8 over
  // all 128 bits. Two equal ids would take ~1000^2 / 2^129 ~ 1e-33.
  std::set<std::string> ids;
  std::array<int, 128> ones{};
  for (int k = 0; k < 1000; ++k) {
    const std::string id = api::new_id();
    REQUIRE(id.size() == 32);
    for (std::size_t i = 0; i < id.size(); ++i) {
      const char c = id[i];
      REQUIRE(((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f')));
      const int digit = c <= '9' ? c - '0' : c - 'a' + 10;
      for (std::size_t b = 0; b < 4; ++b) ones[4 * i + b] += (digit >> b) & 1;
    }
    ids.insert(id);
  }
  CHECK(ids.size() == 1000);
  for (const int n : ones) CHECK((n >= 400 && n <= 600));
}

TEST_CASE("the JSON codec keeps jx and jy of each cell apart, with their signs, row-major") {
  // 3 columns, 2 rows; no two values alike, and of both signs.
  sim::FlowField f{3, 2, {0.5, -0.25, 0, 1.5, 0, -2}, {-0.75, 0.125, 3, 0, -1, 0.25}};
  const json j = api::flow_to_json(f, {0.1, 0.2}, 2.0);
  REQUIRE(j["cells"].size() == 6);
  const json& c = j["cells"][4];  // X = 1, Y = 1
  CHECK(c["X"] == 1);
  CHECK(c["Y"] == 1);
  CHECK(c["jx"] == 0.0);
  CHECK(c["jy"] == -1.0);
  CHECK(j["cells"][1]["jx"] == -0.25);  // X = 1, Y = 0
  CHECK(j["cells"][1]["jy"] == 0.125);
  CHECK(j["cells"][5]["jx"] == -2.0);  // X = 2, Y = 1
  CHECK(j["cells"][5]["jy"] == 0.25);
  CHECK(j["columns"] == 3);
  CHECK(j["rows"] == 2);
}

TEST_CASE("a flow field with jx != jy reaches /flow and /flow.svg with both components and their signs") {
  // The service's run and one run here of the same parameters are
  // bit-identical (same build, one thread), so every served cell must be the
  // one sim::run computed: a swap or a sign flip in the job runner's arrays,
  // the store, the route or the codec shows.
  const std::string body =
      R"({"gamma": 2.71, "periods_transient": 5, "periods_measure": 20, "snapshot_every": 0, "seed": 2})";
  const api::ParsedParams parsed = api::params_from_json(json::parse(body));
  REQUIRE(parsed.errors.empty());
  const sim::RunResult here = sim::run(parsed.params);

  test::TempDir dir;
  test::Service service(dir.file("jobs.db"));
  auto c = service.client();
  const std::string id = submit(c, body);
  REQUIRE(wait_for(c, id, {"succeeded", "failed"})["state"] == "succeeded");
  const json flow = body_of(c.Get(("/v1/jobs/" + id + "/flow").c_str()));
  REQUIRE(flow["columns"] == here.flow.columns);
  REQUIRE(flow["rows"] == here.flow.rows);
  REQUIRE(flow["cells"].size() == here.flow.jx.size());
  int differ = 0, signs[4] = {0, 0, 0, 0};  // jx > 0, jx < 0, jy > 0, jy < 0
  std::vector<test::ArrowCell> drawn;
  for (const json& cell : flow["cells"]) {
    const int X = cell["X"], Y = cell["Y"];
    const double jx = cell["jx"], jy = cell["jy"];
    CAPTURE(X);
    CAPTURE(Y);
    CHECK(jx == here.flow.Jx(X, Y));
    CHECK(jy == here.flow.Jy(X, Y));
    differ += jx != jy;
    signs[0] += jx > 0.05, signs[1] += jx<-0.05, signs[2] += jy> 0.05, signs[3] += jy < -0.05;
    if (jx != 0 || jy != 0) drawn.push_back({X, Y, jx, jy});
  }
  MESSAGE(differ << " cells with jx != jy; |j| > 0.05: jx+ " << signs[0] << ", jx- " << signs[1] << ", jy+ " << signs[2]
                 << ", jy- " << signs[3]);
  // The field must be able to show a swap and a sign flip of each component.
  CHECK(differ > 50);
  for (int k : signs) CHECK(k >= 5);
  CHECK(flow["J"].get<double>() == here.J);

  const auto svg = c.Get(("/v1/jobs/" + id + "/flow.svg").c_str());
  REQUIRE(svg);
  REQUIRE(svg->status == 200);
  test::check_flow_arrows(svg->body, drawn, flow["columns"], 26.0 / 2.0, flow["Ybar"]);
}

TEST_CASE("the flow picture of a job given omega0 instead of gamma names the Gamma that omega0 implies") {
  // Gamma = b omega0^2 / g (docs/model.md): derive() gives the number the
  // title must print, 4.4 with the default b = 1.1 and g = 1. Before, such a
  // title said "Gamma = 0.0".
  const std::string body = R"({"omega0": 2.0, "periods_transient": 1, "periods_measure": 2, "snapshot_every": 0})";
  const api::ParsedParams parsed = api::params_from_json(json::parse(body));
  REQUIRE(parsed.errors.empty());
  const double Gamma = sim::derive(sim::with_defaults(parsed.params)).Gamma;
  REQUIRE(Gamma == doctest::Approx(4.4));

  test::TempDir dir;
  test::Service service(dir.file("jobs.db"));
  auto c = service.client();
  const std::string id = submit(c, body);
  REQUIRE(wait_for(c, id, {"succeeded", "failed"})["state"] == "succeeded");
  const auto svg = c.Get(("/v1/jobs/" + id + "/flow.svg").c_str());
  REQUIRE(svg);
  REQUIRE(svg->status == 200);
  CHECK(svg->body.find("Gamma = " + json(Gamma).dump()) != std::string::npos);
}

TEST_CASE("invalid parameters are 400 with every offending field named") {
  test::TempDir dir;
  test::Service service(dir.file("jobs.db"));
  auto c = service.client();
  const auto r = post_json(c, "/v1/jobs", R"({"gamma": -1, "particles": "many", "colour": "red", "seed": 1.5})");
  check_problem(r, 400, "/v1/jobs");
  CHECK(error_fields(r) == std::set<std::string>{"gamma", "particles", "colour", "seed"});
  const json problem = json::parse(r->body);
  for (const json& e : problem["errors"]) CHECK(!e["message"].get<std::string>().empty());
}

TEST_CASE("a body that is not JSON, not an object, or not sent as JSON is refused") {
  test::TempDir dir;
  test::Service service(dir.file("jobs.db"));
  auto c = service.client();
  check_problem(post_json(c, "/v1/jobs", "{\"gamma\": "), 400, "/v1/jobs");
  check_problem(post_json(c, "/v1/jobs", "[1, 2]"), 400, "/v1/jobs");
  check_problem(c.Post("/v1/jobs", "gamma=1.44", "application/x-www-form-urlencoded"), 415, "/v1/jobs");
}

TEST_CASE("a chunked body is 411 and a body over the limit is 413") {
  test::TempDir dir;
  test::ServiceConfig config;
  config.http.max_body_bytes = 1024;
  test::Service service(dir.file("jobs.db"), config);
  auto c = service.client();
  // The body goes with the headers: the server answers before reading it and
  // closes, so a client still streaming chunks would see a broken pipe.
  const auto chunked =
      c.Post("/v1/jobs", {{"Transfer-Encoding", "chunked"}}, "2\r\n{}\r\n0\r\n\r\n", "application/json");
  check_problem(chunked, 411, "/v1/jobs");
  check_problem(post_json(c, "/v1/jobs", "{\"seed\": 1" + std::string(2000, ' ') + "}"), 413, "/v1/jobs");
}

TEST_CASE("jobs beyond the server's limits are refused naming the limit") {
  test::TempDir dir;
  test::ServiceConfig config;
  config.limits.max_particles = 500;
  config.limits.max_work = 1e6;
  config.limits.max_snapshots = 50;
  test::Service service(dir.file("jobs.db"), config);
  auto c = service.client();
  auto r = post_json(c, "/v1/jobs", R"({"particles": 501})");
  check_problem(r, 400, "/v1/jobs");
  CHECK(error_fields(r) == std::set<std::string>{"particles"});
  CHECK(json::parse(r->body)["detail"].get<std::string>().find("500") != std::string::npos);
  r = post_json(c, "/v1/jobs", R"({"particles": 400, "periods_measure": 5000})");
  check_problem(r, 400, "/v1/jobs");
  CHECK(json::parse(r->body)["detail"].get<std::string>().find("work") != std::string::npos);
  r = post_json(c, "/v1/jobs", R"({"snapshot_every": 1})");
  check_problem(r, 400, "/v1/jobs");
  CHECK(error_fields(r) == std::set<std::string>{"snapshot_every"});
}

TEST_CASE("a NUL byte or a key given twice in a JSON body is 400") {
  test::TempDir dir;
  test::Service service(dir.file("jobs.db"));
  auto c = service.client();
  // The parser would stop at the NUL and create a default job.
  const std::string nul = std::string(R"({"seed": 1})") + '\0' + R"({"gamma": -1} junk)";
  auto r = post_json(c, "/v1/jobs", nul);
  check_problem(r, 400, "/v1/jobs");
  CHECK(json::parse(r->body)["detail"].get<std::string>().find("NUL byte at offset 11") != std::string::npos);
  r = post_json(c, "/v1/jobs", R"({"gamma": 1.5, "seed": 2, "gamma": 2})");
  check_problem(r, 400, "/v1/jobs");
  CHECK(error_fields(r) == std::set<std::string>{"gamma"});
  CHECK(body_of(c.Get("/v1/jobs"))["jobs"].empty());
  // The same key in two objects is no repetition.
  json doc;
  CHECK_FALSE(api::parse_request(R"({"a": {"k": 1}, "b": [{"k": 2}], "k": 3})", std::nullopt, doc));
  CHECK(doc["k"] == 3);
}

TEST_CASE("a job whose time step makes it endless is refused naming dt_max") {
  test::TempDir dir;
  test::Service service(dir.file("jobs.db"));
  auto c = service.client();
  // (300 + 2.75 T) / 1e-300 steps: beyond any limit, where the run would
  // otherwise spin for ever in its settling.
  auto r = post_json(c, "/v1/jobs", R"({"dt_max": 1e-300, "periods_transient": 1, "periods_measure": 1})");
  check_problem(r, 400, "/v1/jobs");
  CHECK(error_fields(r) == std::set<std::string>{"dt_max"});
  // 1e5 particles x 2000 periods at dt_max = 1e-5: 1.1e9 steps alone.
  r = post_json(c, "/v1/jobs", R"({"dt_max": 1e-5, "periods_measure": 1800})");
  CHECK(error_fields(r) == std::set<std::string>{"dt_max"});
}

TEST_CASE("a job whose derived defaults are out of range is refused at submission") {
  test::TempDir dir;
  test::Service service(dir.file("jobs.db"));
  auto c = service.client();
  // bottom_damping defaults to eta = -ln(0.9) / 1e-300, beyond its [0, 1e6].
  const auto r = post_json(c, "/v1/jobs", R"({"collision_time": 1e-300})");
  check_problem(r, 400, "/v1/jobs");
  CHECK(error_fields(r) == std::set<std::string>{"bottom_damping"});
}

TEST_CASE("a full queue is 503 with Retry-After") {
  test::TempDir dir;
  test::ServiceConfig config;
  config.workers = 1;
  config.limits.max_queued = 2;
  test::Service service(dir.file("jobs.db"), config);
  auto c = service.client();
  const std::string running = submit(c, long_run);
  wait_for(c, running, {"running"});
  submit(c, long_run);
  submit(c, long_run);
  const auto r = post_json(c, "/v1/jobs", long_run);
  check_problem(r, 503, "/v1/jobs");
  CHECK(r->get_header_value("Retry-After") == "30");
}

TEST_CASE("the same Idempotency-Key returns the same job; with other parameters it is 422") {
  test::TempDir dir;
  test::Service service(dir.file("jobs.db"));
  auto c = service.client();
  const auto first = post_json(c, "/v1/jobs", short_run, {{"Idempotency-Key", "study-7-run-1"}});
  const auto again = post_json(c, "/v1/jobs", short_run, {{"Idempotency-Key", "study-7-run-1"}});
  REQUIRE(first);
  REQUIRE(again);
  CHECK(first->status == 201);
  CHECK(again->status == 200);
  CHECK(body_of(first)["id"] == body_of(again)["id"]);
  // Equal parameters written differently are the same request.
  const auto reordered = post_json(c, "/v1/jobs", R"({"seed": 3, "snapshot_every": 2, "periods_measure": 4,
                                                      "periods_transient": 2, "gamma": 1.44})",
                                   {{"Idempotency-Key", "study-7-run-1"}});
  CHECK(body_of(reordered)["id"] == body_of(first)["id"]);
  check_problem(post_json(c, "/v1/jobs", R"({"seed": 4})", {{"Idempotency-Key", "study-7-run-1"}}), 422, "/v1/jobs");
  check_problem(post_json(c, "/v1/jobs", short_run, {{"Idempotency-Key", std::string(300, 'k')}}), 400, "/v1/jobs");
}

TEST_CASE("listing pages newest first through every job exactly once, filtered by state") {
  test::TempDir dir;
  test::ServiceConfig config;
  config.workers = 1;
  test::Service service(dir.file("jobs.db"), config);
  auto c = service.client();
  std::vector<std::string> ids;
  for (int i = 0; i < 5; ++i) ids.push_back(submit(c, long_run));
  std::vector<std::string> seen;
  std::string token;
  for (int page = 0; page < 10; ++page) {
    const std::string path = "/v1/jobs?limit=2" + (token.empty() ? "" : "&page_token=" + token);
    const json body = body_of(c.Get(path.c_str()));
    CHECK(body["jobs"].size() <= 2);
    for (const json& j : body["jobs"]) seen.push_back(j["id"]);
    if (body["next_page_token"].is_null()) break;
    token = body["next_page_token"];
  }
  CHECK(seen == std::vector<std::string>(ids.rbegin(), ids.rend()));
  wait_for(c, ids[0], {"running"});
  const json running = body_of(c.Get("/v1/jobs?state=running"));
  REQUIRE(running["jobs"].size() == 1);
  CHECK(running["jobs"][0]["id"] == ids[0]);
  check_problem(c.Get("/v1/jobs?state=sleeping"), 400, "/v1/jobs");
  check_problem(c.Get("/v1/jobs?limit=0"), 400, "/v1/jobs");
  check_problem(c.Get("/v1/jobs?limit=101"), 400, "/v1/jobs");
  check_problem(c.Get("/v1/jobs?page_token=bogus"), 400, "/v1/jobs");
}

TEST_CASE("cancel stops a running job within a period and a queued one at once") {
  test::TempDir dir;
  test::ServiceConfig config;
  config.workers = 1;
  test::Service service(dir.file("jobs.db"), config);
  auto c = service.client();
  const std::string running = submit(c, long_run);
  const std::string queued = submit(c, long_run);
  wait_for(c, running, {"running"});

  const auto q = c.Post(("/v1/jobs/" + queued + ":cancel").c_str());
  REQUIRE(q);
  CHECK(q->status == 200);
  CHECK(body_of(q)["state"] == "cancelled");

  const auto started = std::chrono::steady_clock::now();
  const auto r = c.Post(("/v1/jobs/" + running + ":cancel").c_str());
  REQUIRE(r);
  CHECK(r->status == 200);
  CHECK(body_of(r)["cancel_requested"] == true);
  const json done = wait_for(c, running, {"cancelled"}, 5);
  // A period at the defaults is about 5 ms of wall time; a second is generous.
  CHECK(std::chrono::steady_clock::now() - started < std::chrono::seconds(1));
  CHECK(done["progress"]["fraction"].get<double>() < 1);
  check_problem(c.Get(("/v1/jobs/" + running + "/result").c_str()), 409, "/v1/jobs/" + running + "/result");
  // Cancelling again changes nothing.
  CHECK(c.Post(("/v1/jobs/" + running + ":cancel").c_str())->status == 200);
}

TEST_CASE("delete removes a finished job with its data and refuses an unfinished one") {
  test::TempDir dir;
  test::ServiceConfig config;
  config.workers = 1;
  test::Service service(dir.file("jobs.db"), config);
  auto c = service.client();
  const std::string done = submit(c, short_run);
  wait_for(c, done, {"succeeded"});
  const std::string running = submit(c, long_run);
  wait_for(c, running, {"running"});
  check_problem(c.Delete(("/v1/jobs/" + running).c_str()), 409, "/v1/jobs/" + running);
  check_problem(c.Post(("/v1/jobs/" + done + ":cancel").c_str()), 409, "/v1/jobs/" + done + ":cancel");
  const auto r = c.Delete(("/v1/jobs/" + done).c_str());
  REQUIRE(r);
  CHECK(r->status == 204);
  check_problem(c.Get(("/v1/jobs/" + done).c_str()), 404, "/v1/jobs/" + done);
  CHECK(service.store().list_snapshots(done).empty());
  CHECK_FALSE(service.store().get_array(done, "flow_jx"));
}

TEST_CASE("results of an unfinished job are 409, unknown jobs and snapshots 404") {
  test::TempDir dir;
  test::ServiceConfig config;
  config.workers = 1;
  test::Service service(dir.file("jobs.db"), config);
  auto c = service.client();
  const std::string id = submit(c, long_run);
  for (const std::string tail : {"/result", "/flow"})
    check_problem(c.Get(("/v1/jobs/" + id + tail).c_str()), 409, "/v1/jobs/" + id + tail);
  for (const std::string tail : {"", "/result", "/flow", "/snapshots", "/snapshots/0"})
    check_problem(c.Get(("/v1/jobs/feedbeef" + tail).c_str()), 404, "/v1/jobs/feedbeef" + tail);
  check_problem(c.Get(("/v1/jobs/" + id + "/snapshots/99").c_str()), 404, "/v1/jobs/" + id + "/snapshots/99");
  check_problem(c.Get(("/v1/jobs/" + id + "/snapshots/-1").c_str()), 400, "/v1/jobs/" + id + "/snapshots/-1");
  check_problem(c.Get(("/v1/jobs/" + id + "/snapshots/x").c_str()), 400, "/v1/jobs/" + id + "/snapshots/x");
}

TEST_CASE("unknown routes are 404 and wrong methods 405, both as problems") {
  test::TempDir dir;
  test::Service service(dir.file("jobs.db"));
  auto c = service.client();
  check_problem(c.Get("/v2/everything"), 404, "/v2/everything");
  const auto r = c.Put("/v1/jobs", "{}", "application/json");
  check_problem(r, 405, "/v1/jobs");
  CHECK(r->get_header_value("Allow") == "POST, GET");
}

TEST_CASE("healthz, metrics and the OpenAPI document are served") {
  test::TempDir dir;
  test::Service service(dir.file("jobs.db"));
  auto c = service.client();
  const auto health = c.Get("/healthz");
  REQUIRE(health);
  CHECK(health->status == 200);
  CHECK(body_of(health)["status"] == "ok");
  const std::string id = submit(c, short_run);
  wait_for(c, id, {"succeeded"});
  const auto metrics = c.Get("/metrics");
  REQUIRE(metrics);
  CHECK(metrics->get_header_value("Content-Type").starts_with("text/plain"));
  for (const char* line :
       {"grainflow_jobs{state=\"succeeded\"} 1", "grainflow_queue_depth 0",
        "grainflow_http_requests_total{method=\"POST\",route=\"/v1/jobs\",status=\"201\"} 1",
        "grainflow_http_request_duration_seconds_count{route=\"/v1/jobs/{id}\"}", "grainflow_particle_steps_total "})
    CHECK_MESSAGE(metrics->body.find(line) != std::string::npos, line);
  CHECK(metrics->body.find("grainflow_particle_steps_total 0\n") == std::string::npos);
  const auto yaml = c.Get("/openapi.yaml");
  REQUIRE(yaml);
  CHECK(yaml->body.starts_with("openapi: 3.1"));
}

TEST_CASE("with a token every route but healthz needs the bearer token") {
  test::TempDir dir;
  test::ServiceConfig config;
  config.http.token = "s3cret-token-0123456789";
  test::Service service(dir.file("jobs.db"), config);
  auto c = service.client();
  for (const char* open : {"/healthz", "/", "/app.js"}) CHECK(c.Get(open)->status == 200);
  for (const char* path : {"/v1/jobs", "/metrics", "/openapi.yaml"}) {
    const auto r = c.Get(path);
    check_problem(r, 401, path);
    CHECK(r->get_header_value("WWW-Authenticate") == "Bearer");
  }
  check_problem(c.Get("/v1/jobs", {{"Authorization", "Bearer wrong"}}), 401, "/v1/jobs");
  check_problem(c.Get("/v1/jobs", {{"Authorization", "Basic czNjcmV0"}}), 401, "/v1/jobs");
  CHECK(c.Get("/v1/jobs", {{"Authorization", "Bearer s3cret-token-0123456789"}})->status == 200);
}

TEST_CASE("every file of web/ is served at its path with its media type, without a token") {
  test::TempDir dir;
  test::ServiceConfig config;
  config.http.token = "s3cret-token-0123456789";
  test::Service service(dir.file("jobs.db"), config);
  auto c = service.client();
  std::set<std::string> paths;
  for (const server::WebFile& f : server::web_files()) {
    INFO(f.path);
    paths.insert(std::string(f.path));
    const auto r = c.Get(std::string(f.path));
    REQUIRE(r);
    CHECK(r->status == 200);
    const std::string type = f.path == "/"              ? "text/html; charset=utf-8"
                             : f.path.ends_with(".js")  ? "text/javascript; charset=utf-8"  // modules need it
                             : f.path.ends_with(".css") ? "text/css; charset=utf-8"
                                                        : "a suffix without a media type";
    CHECK(f.content_type == type);
    CHECK(r->get_header_value("Content-Type") == type);
    CHECK(r->body == f.body);
  }
  // The page, its style sheet and its modules: the entry, one per view, the player.
  for (const char* path : {"/", "/style.css", "/app.js", "/api.js", "/player.js", "/svg.js", "/views/overview.js",
                           "/views/job.js", "/views/sweep.js"})
    CHECK_MESSAGE(paths.count(path), path);
  // A module that is not there is a 404, and what is not the page's still needs the token.
  check_problem(c.Get("/views/nowhere.js"), 404, "/views/nowhere.js");
  check_problem(c.Get("/v1/jobs.js"), 401, "/v1/jobs.js");
}

TEST_CASE("the bearer scheme is case-insensitive") {
  test::TempDir dir;
  test::ServiceConfig config;
  config.http.token = "s3cret-token-0123456789";
  test::Service service(dir.file("jobs.db"), config);
  auto c = service.client();
  for (const char* scheme : {"bearer ", "BEARER ", "Bearer  "})
    CHECK_MESSAGE(
        c.Get("/v1/jobs", {{"Authorization", std::string(scheme) + "s3cret-token-0123456789"}})->status == 200, scheme);
  check_problem(c.Get("/v1/jobs", {{"Authorization", "Bearers3cret-token-0123456789"}}), 401, "/v1/jobs");
  check_problem(c.Get("/v1/jobs", {{"Authorization", "bearer"}}), 401, "/v1/jobs");
}

TEST_CASE("a job running when the service stops runs again after a restart and queued jobs are kept") {
  test::TempDir dir;
  const std::string db = dir.file("jobs.db");
  std::string running, queued;
  {
    test::ServiceConfig config;
    config.workers = 1;
    test::Service service(db, config);
    auto c = service.client();
    running = submit(c, R"({"periods_transient": 2, "periods_measure": 400, "snapshot_every": 0})");
    queued = submit(c, short_run);
    wait_for(c, running, {"running"});
  }  // stopped as by SIGTERM
  {
    store::JobStore store(db);
    CHECK(store.get_job(running)->state == store::JobState::queued);
    CHECK(store.get_job(running)->attempts == 0);  // a graceful stop is not a failed attempt
    CHECK(store.get_job(queued)->state == store::JobState::queued);
  }
  test::Service service(db);
  auto c = service.client();
  CHECK(wait_for(c, running, {"succeeded", "failed"})["state"] == "succeeded");
  CHECK(wait_for(c, queued, {"succeeded", "failed"})["state"] == "succeeded");
}

TEST_CASE("a path that is not UTF-8 and a number beyond a double are problems, not crashes") {
  test::TempDir dir;
  test::Service service(dir.file("jobs.db"));
  auto c = service.client();
  const auto r = c.Get("/%FF");
  REQUIRE(r);
  CHECK(r->status == 404);
  CHECK(r->get_header_value("Content-Type") == "application/problem+json");
  CHECK(c.Get("/v1/jobs/abc/snapshots/%FF")->status == 400);
  check_problem(post_json(c, "/v1/jobs", R"({"gamma": 1e400})"), 400, "/v1/jobs");
  const auto wide = post_json(c, "/v1/jobs", R"({"width": 1000000, "diameter": 0.0001})");
  check_problem(wide, 400, "/v1/jobs");
  CHECK(error_fields(wide).count("width") == 1);
  CHECK(c.Get("/healthz")->status == 200);  // still serving
}
