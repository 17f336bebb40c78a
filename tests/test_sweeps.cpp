// Sweeps and pictures over HTTP against the real server on a loopback port.

#include "support.hpp"  // Eigen before httplib: its resolv.h defines _res, an Eigen parameter name
#include "service_fixture.hpp"

#include <doctest/doctest.h>

#include <set>

using namespace grainflow;
using nlohmann::json;
using test::body_of;
using test::error_fields;
using test::post_json;
using test::wait_sweep;

namespace {

const std::string short_base = R"({"periods_transient": 2, "periods_measure": 4, "snapshot_every": 3})";

}  // namespace

TEST_CASE("a sweep runs one child per combination and tabulates J and R over seeds") {
  test::TempDir dir;
  test::Service service(dir.file("jobs.db"));
  auto c = service.client();
  const auto r =
      post_json(c, "/v1/sweeps",
                R"({"base": )" + short_base + R"(, "gamma": {"from": 0.5, "to": 2.0, "step": 1.5}, "seeds": 2})");
  REQUIRE(r);
  REQUIRE(r->status == 201);
  const json created = body_of(r);
  const std::string id = created["id"];
  CHECK(r->get_header_value("Location") == "/v1/sweeps/" + id);
  CHECK(created["spec"]["gamma"] == json::array({0.5, 2.0}));
  CHECK(created["spec"]["seeds"] == json::array({1, 2}));
  CHECK(created["progress"]["jobs_total"] == 4);

  const json done = wait_sweep(c, id, {"succeeded", "failed"});
  REQUIRE(done["state"] == "succeeded");
  CHECK(done["progress"]["fraction"] == 1.0);
  REQUIRE(done["curves"].size() == 1);
  const json& points = done["curves"][0]["points"];
  REQUIRE(points.size() == 2);
  for (const json& p : points) {
    // The table against the children's own results.
    std::vector<double> J, psi6;
    for (const json& child : p["jobs"]) {
      const json job = body_of(c.Get(("/v1/jobs/" + child.get<std::string>()).c_str()));
      CHECK(job["sweep_id"] == id);
      CHECK(job["params"]["gamma"] == p["gamma"]);
      const json result = body_of(c.Get(("/v1/jobs/" + child.get<std::string>() + "/result").c_str()));
      J.push_back(result["J"]);
      psi6.push_back(result["psi6_settled"]);
    }
    REQUIRE(J.size() == 2);
    CHECK(p["J"]["count"] == 2);
    // The same two numbers summed in another order: a few ulps. The standard
    // deviation takes differences from the rounded mean, off by
    // ulp(mean) / |J0 - J1| relative: 1e-9 holds unless the seeds agree to
    // seven digits.
    CHECK(p["J"]["mean"].get<double>() == test::relative((J[0] + J[1]) / 2, 1e-14));
    CHECK(p["J"]["std"].get<double>() == test::relative(std::abs(J[0] - J[1]) / std::sqrt(2.0), 1e-9));
    // The settled beds' order over the seeds, with the standard error std / sqrt(2) of the mean
    // = |psi0 - psi1| / 2 (the same rounding argument as for J's std).
    CHECK(p["psi6_settled"]["count"] == 2);
    CHECK(p["psi6_settled"]["mean"].get<double>() == test::relative((psi6[0] + psi6[1]) / 2, 1e-14));
    CHECK(p["psi6_settled"]["stderr"].get<double>() == test::relative(std::abs(psi6[0] - psi6[1]) / 2, 1e-9));
    CHECK(p["psi6_mean"]["count"] == 2);
    CHECK(p["psi6_mean"].contains("stderr"));
  }
  // Two points are too few for an onset; the estimate says why.
  CHECK(done["curves"][0]["gamma_c"]["found"] == false);
  CHECK(!done["curves"][0]["gamma_c"]["reason"].get<std::string>().empty());

  const auto svg = c.Get(("/v1/sweeps/" + id + "/J.svg").c_str());
  REQUIRE(svg);
  CHECK(svg->status == 200);
  CHECK(svg->get_header_value("Content-Type") == "image/svg+xml");
  CHECK(svg->body.find("class=\"point\"") != std::string::npos);
  CHECK(c.Get(("/v1/sweeps/" + id + "/R.svg").c_str())->status == 200);

  const json list = body_of(c.Get("/v1/sweeps?limit=1"));
  REQUIRE(list["sweeps"].size() == 1);
  CHECK(list["sweeps"][0]["id"] == id);
}

TEST_CASE("cancelling a sweep cancels its children") {
  test::TempDir dir;
  test::ServiceConfig config;
  config.workers = 1;
  test::Service service(dir.file("jobs.db"), config);
  auto c = service.client();
  const json s = body_of(post_json(
      c, "/v1/sweeps", R"({"base": {"periods_measure": 20000, "snapshot_every": 0}, "gamma": [1.0, 1.5, 2.0]})"));
  const std::string id = s["id"];
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (body_of(c.Get(("/v1/sweeps/" + id).c_str()))["progress"]["jobs_by_state"]["running"] != 1 &&
         std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  const auto r = c.Post(("/v1/sweeps/" + id + ":cancel").c_str());
  REQUIRE(r);
  CHECK(r->status == 200);
  const json done = wait_sweep(c, id, {"cancelled"}, 10);
  CHECK(done["progress"]["jobs_by_state"]["cancelled"] == 3);
  CHECK(done["cancel_requested"] == true);
}

TEST_CASE("a sweep survives a restart and finishes") {
  test::TempDir dir;
  const std::string db = dir.file("jobs.db");
  std::string id;
  {
    test::ServiceConfig config;
    config.workers = 1;
    test::Service service(db, config);
    auto c = service.client();
    id = body_of(
        post_json(c, "/v1/sweeps", R"({"base": )" + short_base + R"(, "gamma": [0.8, 1.6], "seeds": [5]})"))["id"];
  }
  test::Service service(db);
  auto c = service.client();
  CHECK(wait_sweep(c, id, {"succeeded", "failed"})["state"] == "succeeded");
}

TEST_CASE("bad sweeps are 400 naming the member") {
  test::TempDir dir;
  test::Service service(dir.file("jobs.db"));
  auto c = service.client();
  auto r =
      post_json(c, "/v1/sweeps",
                R"({"base": {"particles": 0}, "gamma": {"from": 1, "to": 0.5, "step": 0.1}, "seeds": 0, "colour": 1})");
  REQUIRE(r);
  CHECK(r->status == 400);
  CHECK(r->get_header_value("Content-Type") == "application/problem+json");
  CHECK(error_fields(r) == std::set<std::string>{"colour", "gamma.to", "seeds"});
  r = post_json(c, "/v1/sweeps", R"({"base": {"particles": 0}, "gamma": [1, -2]})");
  CHECK(error_fields(r) == std::set<std::string>{"base.particles", "gamma"});
  r = post_json(c, "/v1/sweeps", R"({"gamma": {"from": 0.1, "to": 1000, "step": 0.01}})");
  CHECK(r->status == 400);
  CHECK(error_fields(r) == std::set<std::string>{"gamma"});
  r = post_json(c, "/v1/sweeps", R"({"seeds": [1.5]})");
  CHECK(error_fields(r) == std::set<std::string>{"seeds"});
  CHECK(c.Get("/v1/sweeps/nope")->status == 404);
}

TEST_CASE("a sweep over omega0 and a contact law given as stiffness and damping is accepted") {
  test::TempDir dir;
  test::Service service(dir.file("jobs.db"));
  auto c = service.client();
  const auto r =
      post_json(c, "/v1/sweeps",
                R"({"base": {"omega0": 1.2, "stiffness": 500, "damping": 1, "periods_measure": 2}, "seeds": 2})");
  REQUIRE(r);
  CHECK(r->status == 201);
  const json s = json::parse(r->body);
  CHECK(s["spec"]["seeds"] == json::array({1, 2}));
  CHECK_FALSE(s["spec"].contains("gamma"));
}

TEST_CASE("a job serves its flow field and snapshots as SVG pictures") {
  test::TempDir dir;
  test::Service service(dir.file("jobs.db"));
  auto c = service.client();
  const std::string id = body_of(post_json(c, "/v1/jobs", short_base))["id"];
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (body_of(c.Get(("/v1/jobs/" + id).c_str()))["state"] != "succeeded" &&
         std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  const auto flow = c.Get(("/v1/jobs/" + id + "/flow.svg").c_str());
  REQUIRE(flow);
  CHECK(flow->status == 200);
  CHECK(flow->get_header_value("Content-Type") == "image/svg+xml");
  CHECK(flow->body.find("class=\"arrow\"") != std::string::npos);
  const auto snap = c.Get(("/v1/jobs/" + id + "/snapshots/1.svg").c_str());
  REQUIRE(snap);
  CHECK(snap->status == 200);
  std::size_t circles = 0;
  for (std::size_t pos = 0; (pos = snap->body.find("class=\"particle\"", pos)) != std::string::npos; ++pos) ++circles;
  CHECK(circles == 100);
  CHECK(c.Get(("/v1/jobs/" + id + "/snapshots/99.svg").c_str())->status == 404);
  const json params = body_of(c.Get("/v1/params"));
  CHECK(params["params"].size() > 20);
  CHECK(params["params"][0]["name"] == "particles");
  CHECK(params["params"][0]["default"] == 100);
  CHECK(c.Get("/")->get_header_value("Content-Type").starts_with("text/html"));
}

TEST_CASE("a sweep point carries J, J_corrected, J2_corrected and R with standard errors, and gamma_c by each method") {
  test::TempDir dir;
  test::Service service(dir.file("jobs.db"));
  auto c = service.client();
  // 20 measured periods: 20 blocks of one period, enough for error bars.
  const std::string base = R"({"periods_transient": 2, "periods_measure": 20, "snapshot_every": 0})";
  const auto r = post_json(
      c, "/v1/sweeps", R"({"base": )" + base + R"(, "gamma": [1.5, 2.0, 2.5], "seeds": 2, "onset_method": "hinge_J"})");
  REQUIRE(r);
  REQUIRE(r->status == 201);
  const std::string id = body_of(r)["id"];
  CHECK(body_of(r)["spec"]["onset_method"] == "hinge_J");
  const json done = wait_sweep(c, id, {"succeeded", "failed"});
  REQUIRE(done["state"] == "succeeded");
  const json& curve = done["curves"][0];
  for (const json& p : curve["points"]) {
    std::vector<double> J2c, J2c_se;
    for (const json& child : p["jobs"]) {
      const json result = body_of(c.Get(("/v1/jobs/" + child.get<std::string>() + "/result").c_str()));
      REQUIRE(result["J2_corrected"].is_number());
      J2c.push_back(result["J2_corrected"]);
      J2c_se.push_back(result["J2_corrected_stderr"]);
    }
    const double mean = (J2c[0] + J2c[1]) / 2;
    CHECK(p["J2_corrected"]["mean"].get<double>() == doctest::Approx(mean).epsilon(1e-12));
    // The larger of the between-seed and within-run errors of the mean.
    const double between = std::abs(J2c[0] - J2c[1]) / 2, within = std::hypot(J2c_se[0], J2c_se[1]) / 2;
    CHECK(p["J2_corrected"]["stderr"].get<double>() == doctest::Approx(std::max(between, within)).epsilon(1e-9));
    CHECK(p["J_corrected"]["mean"].get<double>() == doctest::Approx(std::sqrt(std::max(mean, 0.0))).epsilon(1e-12));
    CHECK(p["J"]["stderr"].get<double>() > 0);
    CHECK(p["R"].contains("stderr"));
  }
  // gamma_c follows the chosen method; both are reported.
  CHECK(curve["gamma_c"]["method"] == "hinge_J");
  CHECK(curve["gamma_c_methods"]["hinge_J"] == curve["gamma_c"]);
  CHECK(curve["gamma_c_methods"]["hinge_J2_corrected"]["method"] == "hinge_J2_corrected");
  const std::string svg = c.Get(("/v1/sweeps/" + id + "/J.svg").c_str())->body;
  CHECK(svg.find("class=\"point second\"") != std::string::npos);
  CHECK(svg.find("standard error of the seed mean") != std::string::npos);

  const auto bad = post_json(c, "/v1/sweeps", R"({"gamma": [1, 2], "onset_method": "guess"})");
  CHECK(bad->status == 400);
  CHECK(error_fields(bad) == std::set<std::string>{"onset_method"});
}

TEST_CASE("a sweep larger than the queue can ever hold is 400 naming the limit; one that must wait is 503 saying why") {
  test::TempDir dir;
  test::ServiceConfig config;
  config.workers = 1;
  config.limits.max_queued = 6;
  test::Service service(dir.file("jobs.db"), config);
  auto c = service.client();
  // 7 children on an empty queue of at most 6: it could never be taken.
  auto r = post_json(c, "/v1/sweeps", R"({"base": {"periods_measure": 20000, "snapshot_every": 0}, "seeds": 7})");
  REQUIRE(r);
  CHECK(r->status == 400);
  CHECK(error_fields(r) == std::set<std::string>{"seeds"});
  CHECK(body_of(r)["detail"].get<std::string>().find("queue of this server holds at most 6") != std::string::npos);
  // 6 fit; with them waiting (one running), 3 more must wait for 2 to start.
  r = post_json(c, "/v1/sweeps", R"({"base": {"periods_measure": 20000, "snapshot_every": 0}, "seeds": 6})");
  REQUIRE(r);
  CHECK(r->status == 201);
  r = post_json(c, "/v1/sweeps", R"({"base": {"periods_measure": 20000, "snapshot_every": 0}, "seeds": 3})");
  REQUIRE(r);
  CHECK(r->status == 503);
  const std::string detail = body_of(r)["detail"];
  MESSAGE(detail);
  CHECK(detail.find("at most 6") != std::string::npos);
  CHECK(detail.find("these 3 jobs") != std::string::npos);
}
