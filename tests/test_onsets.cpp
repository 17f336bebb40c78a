// Adaptive onset studies: the placement rule (sim/onset_study.hpp) on
// hand-made points, and the studies over HTTP against the real server on a
// loopback port (api/onsets.hpp).

#include "support.hpp"  // Eigen before httplib: its resolv.h defines _res, an Eigen parameter name
#include "service_fixture.hpp"

#include "api/onsets.hpp"
#include "sim/onset_study.hpp"
#include "store/clock.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <cstdlib>
#include <map>
#include <random>
#include <set>

using namespace grainflow;
using nlohmann::json;
using test::body_of;
using test::post_json;

namespace {

// J2_corrected = A h + B h^2, h = max(0, Gamma - gamma_c), per seed, plus
// Gaussian noise of standard deviation sigma, which each run also reports
// as its stderr (a run's blocking error is right on average).
// A run measuring `length` times the base's periods has the error
// sigma / sqrt(length). seed_sigma: a seed-to-seed scatter that no run's
// own error shows (and no length shrinks).
struct SyntheticHinge {
  double gamma_c, A, sigma;
  std::mt19937_64 rng;
  double B = 0, seed_sigma = 0;
  double jump = 0;  // J2 steps up by this much at gamma_c
  double normal() {
    // Box-Muller from 53-bit uniforms: the same on every standard library.
    const double u1 = (double(rng() >> 11) + 1) * 0x1.0p-53, u2 = double(rng() >> 11) * 0x1.0p-53;
    return std::sqrt(-2 * std::log(u1)) * std::cos(2 * M_PI * u2);
  }
  double error(int length = 1) const { return sigma / std::sqrt(double(length)); }
  double draw(double gamma, int length = 1) {
    const double h = std::max(0.0, gamma - gamma_c);
    return (gamma > gamma_c ? jump : 0.0) + A * h + B * h * h + error(length) * normal() + seed_sigma * normal();
  }
};

struct StudyRun {
  sim::StudyDecision last;
  int runs = 0;
  std::vector<sim::Placement> placed;  // every round after the coarse one
  int added_at_measured = 0;           // placed runs at a Gamma measured before
};

// The study's loop with the synthetic hinge in place of the workers.
StudyRun run_study(SyntheticHinge& hinge, const sim::StudySettings& s, int coarse_points, int max_runs) {
  std::map<double, sim::CorrectedPoint> points;
  StudyRun out;
  const auto measure = [&](double gamma, int runs, int length) {
    sim::CorrectedPoint& p = points[gamma];
    p.gamma = gamma;
    p.longest = std::max(p.longest, length);
    for (int k = 0; k < runs; ++k) {
      p.J2.push_back(hinge.draw(gamma, length));
      p.J2_stderr.push_back(hinge.error(length));
    }
    out.runs += runs;
  };
  for (double g : sim::coarse_grid(s.gamma_from, s.gamma_to, coarse_points)) measure(g, s.seeds, 1);
  std::optional<double> previous;
  for (int round = 0; round < 1000; ++round) {
    std::vector<sim::CorrectedPoint> v;
    for (const auto& [g, p] : points) v.push_back(p);
    out.last = sim::plan_next_round(v, s, max_runs - out.runs, previous);
    if (out.last.stop != sim::StudyStop::none) break;
    previous = out.last.estimate.found ? std::optional(out.last.estimate.fit.gamma_c) : std::nullopt;
    REQUIRE_FALSE(out.last.next.empty());
    for (const sim::Placement& p : out.last.next) {
      if (points.count(p.gamma)) out.added_at_measured += p.runs;
      measure(p.gamma, p.runs, p.length);
      out.placed.push_back(p);
    }
  }
  return out;
}

const sim::StudySettings paper_like{1.0, 2.0, 0.03, 2, 6};

// A study on J2 = 0.5 + A h above gamma_c = 1.333, errors sigma per run,
// as in a polydisperse bed; it must stop by tolerance with a band that
// holds the truth and a Gamma_c within the tolerance of it.
StudyRun jump_study(double A, double sigma, std::uint64_t seed) {
  SyntheticHinge hinge{1.333, A, sigma, std::mt19937_64(seed)};
  hinge.jump = 0.5;
  StudyRun r = run_study(hinge, paper_like, 6, 200);
  REQUIRE(r.last.stop == sim::StudyStop::tolerance);
  const sim::CorrectedOnsetEstimate& e = r.last.estimate;
  CHECK(e.gamma_c_p16 <= 1.333);
  CHECK(e.gamma_c_p84 >= 1.333);
  CHECK(std::abs(e.fit.gamma_c - 1.333) <= 0.03);
  return r;
}

}  // namespace

TEST_CASE(
    "on a noisy synthetic hinge the study converges to the true Gamma_c within the tolerance, placing its runs near it") {
  // gamma_c = 1.43 and a slope of 3 per unit Gamma, as J2_corrected rises
  // at the paper's parameters (docs/reproduction.md); sigma = 0.03 per run
  // is a 400-period run's error there. Five noise seeds, each must converge.
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    CAPTURE(seed);
    SyntheticHinge hinge{1.43, 3.0, 0.03, std::mt19937_64(seed)};
    const StudyRun r = run_study(hinge, paper_like, 6, 200);
    REQUIRE(r.last.stop == sim::StudyStop::tolerance);
    const sim::CorrectedOnsetEstimate& e = r.last.estimate;
    REQUIRE(e.found);
    CHECK(r.last.band_width <= 0.03);
    CHECK(r.last.bracketed);
    // The band is ~2 sigma wide, so |estimate - truth| <= tolerance is a
    // 2-sigma bound for one study.
    CHECK(std::abs(e.fit.gamma_c - 1.43) <= 0.03);
    // Of the runs placed after the coarse grid (which has one point, 1.4,
    // within 0.1 of the truth) at least 3 in 4 are within 0.1 of it.
    int runs = 0, near = 0;
    for (const sim::Placement& p : r.placed) {
      runs += p.runs;
      near += std::abs(p.gamma - 1.43) <= 0.1 ? p.runs : 0;
      // On the grid of tolerance / 2 from gamma_from, or on a coarse point.
      const double steps = (p.gamma - 1.0) / 0.015;
      const bool coarse = std::abs((p.gamma - 1.0) / 0.2 - std::round((p.gamma - 1.0) / 0.2)) < 1e-6;
      CHECK((std::abs(steps - std::round(steps)) < 1e-6 || coarse));
    }
    CHECK(near >= 0.75 * runs);
    // Cheaper than a grid 1.0-2.0 at the tolerance's spacing, 34 points x 2 seeds.
    CHECK(r.runs < 68);
  }
}

TEST_CASE("on a rise curved as the simulation's the study converges to the true Gamma_c, not to a far-pulled kink") {
  // J2 = 3 h + 3 h^2 (the simulation's J2_corrected at the paper's
  // parameters: 0.56 at Gamma = 1.6, 2.8 at 2.0), sigma = 0.03 per run.
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    CAPTURE(seed);
    SyntheticHinge hinge{1.43, 3.0, 0.03, std::mt19937_64(seed), 3.0};
    const StudyRun r = run_study(hinge, paper_like, 6, 200);
    REQUIRE(r.last.stop == sim::StudyStop::tolerance);
    const sim::CorrectedOnsetEstimate& e = r.last.estimate;
    // Measured: 1.439, 1.446, 1.426, 1.442, 1.435 after 24-36 runs, each
    // band 0.007-0.028 wide; the tolerance is a 2-sigma bound, as above.
    CHECK(std::abs(e.fit.gamma_c - 1.43) <= 0.03);
    CHECK(r.runs < 68);
  }
}

TEST_CASE(
    "a study whose band meets the tolerance stops only when Gamma_c moved by at most half of it since the last round") {
  SyntheticHinge hinge{1.43, 3.0, 0.01, std::mt19937_64(3)};
  std::vector<sim::CorrectedPoint> points;
  for (int k = 0; k <= 20; ++k) {
    const double g = 1.3 + 0.015 * k;
    points.push_back({g, {hinge.draw(g), hinge.draw(g)}, {0.01, 0.01}});
  }
  const sim::StudyDecision first = sim::plan_next_round(points, paper_like, 100, std::nullopt);
  REQUIRE(first.estimate.found);
  REQUIRE(first.band_width <= 0.03);
  REQUIRE(first.bracketed);
  // Gamma_c 1.429, the band 0.007 wide.
  const double gc = first.estimate.fit.gamma_c;
  // No previous estimate (the coarse round): one more round to check it.
  CHECK(first.stop == sim::StudyStop::none);
  CHECK_FALSE(first.next.empty());
  CHECK_FALSE(first.stable);
  // The previous round 0.02 away: more than half the tolerance.
  const sim::StudyDecision moved = sim::plan_next_round(points, paper_like, 100, gc + 0.02);
  CHECK(moved.stop == sim::StudyStop::none);
  CHECK(moved.reason.find("moved") != std::string::npos);
  // 0.01 away: stable, it stops.
  const sim::StudyDecision stable = sim::plan_next_round(points, paper_like, 100, gc - 0.01);
  CHECK(stable.stable);
  CHECK(stable.stop == sim::StudyStop::tolerance);
}

TEST_CASE(
    "where the noise dominates the study adds seeds at measured Gamma values rather than new points beside them") {
  // sigma = 0.3 per run: one run at a point says little, so targets land on
  // measured points again and again; the band needs many seeds there.
  // Seeds only (max_length 1): longer runs would take some of them.
  sim::StudySettings seeds_only = paper_like;
  seeds_only.max_length = 1;
  SyntheticHinge hinge{1.43, 3.0, 0.3, std::mt19937_64(7)};
  const StudyRun r = run_study(hinge, seeds_only, 6, 400);
  std::map<double, int> runs_at;
  for (const sim::Placement& p : r.placed) runs_at[p.gamma] += p.runs;
  int most = 0;
  for (const auto& [g, n] : runs_at) most = std::max(most, n);
  // More than 4 rounds' worth of seeds (4 x 2) at one Gamma.
  CHECK(most > 8);
  CHECK(r.runs <= 400);
}

TEST_CASE("where J2 jumps at the onset the study divides the bracket until it is within the tolerance") {
  // J2 = 0.5 + h above gamma_c = 1.333, errors 0.01 per run, as in a
  // polydisperse bed: no hinge fits (chi^2 ~ 3e3 on 6 degrees of freedom
  // at the end), the resamples stay at the misfit's kink, and the study
  // must place points in the bracket 1.2-1.4 until it is at most 0.03
  // wide; it then holds the truth (measured: 1.33-1.345 for all five noise
  // seeds, after 30 runs).
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    CAPTURE(seed);
    const StudyRun r = jump_study(1.0, 0.01, seed);
    CHECK(r.last.estimate.misfit);
    CHECK(r.last.band_width <= 0.03);
  }
}

TEST_CASE("where the kink sits on the last flat point the study measures above it until the rise is seen there") {
  // J2 = 0.5 + 4 h above gamma_c = 1.333, errors 0.06 per run: a line
  // through the coarse points above (1.4-2.0) meets zero at ~1.21, so the
  // kink sits on the flat point 1.2, and that point alone would count as
  // both sides of the bracket; the errors hide the jump from chi^2. The
  // study must place points in 1.2-1.4 until one within the tolerance above
  // Gamma_c shows the rise (measured: for all five noise seeds the points
  // near the jump then fail the misfit test, and the band is the bracket
  // 1.33-1.345, after 24-30 runs; with the flat point counted as the side
  // above, two of the five stopped at 1.28 and 1.20).
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    CAPTURE(seed);
    jump_study(4.0, 0.06, seed);
  }
}

TEST_CASE("where the runs' own noise dominates, the runs added at a measured Gamma are longer, up to max_length") {
  // The noisy study above: every seed's scatter is its stated error, so
  // within >= between at a point about half the time by chance (3 seeds'
  // s is that uncertain), and longer runs follow there: 2, then 4 times.
  SyntheticHinge hinge{1.43, 3.0, 0.3, std::mt19937_64(7)};
  const StudyRun r = run_study(hinge, paper_like, 6, 400);
  std::set<int> lengths;
  for (const sim::Placement& p : r.placed) lengths.insert(p.length);
  CHECK(lengths.count(2) == 1);
  CHECK(lengths.count(4) == 1);
  CHECK(*lengths.rbegin() == paper_like.max_length);
}

TEST_CASE("where the seeds scatter more than their own errors, the added runs keep the base length") {
  // The runs state 0.03, but the seeds scatter by 0.3: seed-to-seed
  // variation, which longer runs would not shrink.
  SyntheticHinge hinge{1.43, 3.0, 0.03, std::mt19937_64(7), 0, 0.3};
  const StudyRun r = run_study(hinge, paper_like, 6, 400);
  REQUIRE(r.added_at_measured > 0);
  for (const sim::Placement& p : r.placed) CHECK(p.length == 1);
}

TEST_CASE("a study whose tolerance cannot be reached stops when the budget is spent, never beyond it") {
  // sigma = 3 per run against a rise of 3 per unit Gamma: the band stays
  // wide; 40 runs are 12 coarse and 28 placed ones, in rounds of up to 6,
  // the last one cut to what is left.
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    CAPTURE(seed);
    SyntheticHinge hinge{1.43, 3.0, 3.0, std::mt19937_64(seed)};
    const StudyRun r = run_study(hinge, paper_like, 6, 40);
    CHECK(r.last.stop == sim::StudyStop::budget);
    CHECK(r.runs == 40);
  }
  // And a plan with nothing left places nothing.
  SyntheticHinge hinge{1.43, 3.0, 0.03, std::mt19937_64(1)};
  std::vector<sim::CorrectedPoint> points;
  for (double g : sim::coarse_grid(1.0, 2.0, 6)) points.push_back({g, {hinge.draw(g), hinge.draw(g)}, {0.03, 0.03}});
  const sim::StudyDecision d = sim::plan_next_round(points, paper_like, 0, std::nullopt);
  CHECK(d.stop == sim::StudyStop::budget);
  CHECK(d.next.empty());
  const sim::StudyDecision three = sim::plan_next_round(points, paper_like, 3, std::nullopt);
  int placed = 0;
  for (const sim::Placement& p : three.next) placed += p.runs;
  CHECK(placed == 3);
}

TEST_CASE("a study in which nothing flows stops with no_onset instead of placing runs") {
  // Every run without a crossing: J2_corrected = 0 with stderr 0, so no
  // bootstrap resample rises and there is no Gamma_c distribution to sample.
  std::vector<sim::CorrectedPoint> points;
  for (double g : sim::coarse_grid(1.0, 2.0, 6)) points.push_back({g, {0, 0}, {0, 0}});
  const sim::StudyDecision d = sim::plan_next_round(points, paper_like, 100, std::nullopt);
  CHECK(d.stop == sim::StudyStop::no_onset);
  CHECK(d.next.empty());
  CHECK(d.reason.find("widen the range") != std::string::npos);
}

TEST_CASE("the coarse grid runs from gamma_from to gamma_to in equal steps, tidy to nine decimals") {
  CHECK(sim::coarse_grid(1.0, 2.0, 6) == std::vector<double>{1.0, 1.2, 1.4, 1.6, 1.8, 2.0});
  CHECK(sim::coarse_grid(0.5, 0.8, 4) == std::vector<double>{0.5, 0.6, 0.7, 0.8});
}

namespace {

const std::string tiny_base = R"({"periods_transient": 2, "periods_measure": 20, "snapshot_every": 0})";

json wait_onset(httplib::Client& c, const std::string& id, const std::set<std::string>& states, double seconds = 90) {
  return test::wait_for_state(c, "/v1/onsets/" + id, states, seconds);
}

// The database of the test: a SQLite file, or with GRAINFLOW_TEST_POSTGRES
// (tools/with_postgres.sh, ctest onsets_postgres) the throw-away server's database.
std::string test_db(const test::TempDir& dir) {
  if (std::getenv("GRAINFLOW_TEST_POSTGRES") && std::getenv("PGDATABASE"))
    return std::string("postgresql:///") + std::getenv("PGDATABASE");
  return dir.file("jobs.db");
}

}  // namespace

TEST_CASE("a bad onset study is refused with 400 naming each field and its allowed range") {
  test::TempDir dir;
  test::Service service(dir.file("jobs.db"), {.workers = 0});
  auto c = service.client();
  // The problem's body, after checking it is a 400 problem.
  const auto bad = [&](const std::string& body) {
    const auto r = post_json(c, "/v1/onsets", body);
    REQUIRE(r);
    CHECK(r->status == 400);
    CHECK(r->get_header_value("Content-Type") == "application/problem+json");
    return json::parse(r->body);
  };
  const auto error_fields = [](const json& problem) {
    std::set<std::string> fields;
    for (const json& e : problem["errors"]) fields.insert(e["field"].get<std::string>());
    return fields;
  };
  const json problem =
      bad(R"({"gamma": {"from": 1.0, "to": 2.0, "points": 2}, "seeds": 0, "tolerance": 0, "runs_per_round": 500,
                         "budget": {"max_runs": 0, "max_particle_steps": -1}, "colour": 1})");
  CHECK(error_fields(problem) == std::set<std::string>{"gamma.points", "seeds", "tolerance", "runs_per_round",
                                                       "budget.max_runs", "budget.max_particle_steps", "colour"});
  for (const json& e : problem["errors"]) {
    if (e["field"] == "tolerance")
      CHECK(e["message"] == "must be a number from 0.001 to the range's width (gamma.to - gamma.from = 1.0)");
    if (e["field"] == "seeds") CHECK(e["message"] == "must be an integer from 1 to 20");
    if (e["field"] == "gamma.points") CHECK(e["message"] == "must be an integer from 3 to 50");
  }
  CHECK(error_fields(bad(R"({"gamma": {"from": 2.0, "to": 1.0}})")) == std::set<std::string>{"gamma.to"});
  CHECK(error_fields(bad(R"({"gamma": [1, 2]})")) == std::set<std::string>{"gamma"});
  const json method = bad(R"({"gamma": {"from": 1.0, "to": 2.0}, "method": "hinge_J"})");
  CHECK(error_fields(method) == std::set<std::string>{"method"});
  CHECK(error_fields(bad(R"({"gamma": {"from": 1.0, "to": 2.0}, "max_length": 0})")) ==
        std::set<std::string>{"max_length"});
  CHECK(method["errors"][0]["message"] == "must be \"hinge_J2_window\" (the default) or \"hinge_J2_corrected\"");
  CHECK(error_fields(bad(R"({"gamma": {"from": 1.0, "to": 2.0}, "tolerance": 1.5})")) ==
        std::set<std::string>{"tolerance"});
  // A bad run parameter is named by its place in base, a bad Gamma by its end of the range.
  CHECK(error_fields(bad(R"({"base": {"restitution": 2}, "gamma": {"from": -1.0, "to": 2.0}})")) ==
        std::set<std::string>{"base.restitution", "gamma.from"});
  // The coarse round must fit in the budget.
  CHECK(error_fields(
            bad(R"({"gamma": {"from": 1.0, "to": 2.0, "points": 10}, "seeds": 3, "budget": {"max_runs": 20}})")) ==
        std::set<std::string>{"budget.max_runs"});
  CHECK(c.Get("/v1/onsets/nosuchstudy")->status == 404);
  CHECK(post_json(c, "/v1/onsets/nosuchstudy:cancel", "")->status == 404);
}

TEST_CASE("a study's max_length is lowered to the longest run the server's limits allow") {
  test::TempDir dir;
  api::Limits limits;
  limits.max_periods = 100;  // transient 2 + 20 x 4 = 82 fits, 2 + 20 x 5 = 102 does not
  test::Service service(dir.file("jobs.db"), {.workers = 0, .limits = limits});
  auto c = service.client();
  const auto r = post_json(c, "/v1/onsets",
                           R"({"base": )" + tiny_base + R"(, "gamma": {"from": 1.0, "to": 2.0}, "max_length": 8})");
  REQUIRE(r);
  REQUIRE(r->status == 201);
  CHECK(body_of(r)["spec"]["max_length"] == 4);
}

TEST_CASE("a small onset study runs round after round on the workers and stops by tolerance or budget") {
  test::TempDir dir;
  test::Service service(dir.file("jobs.db"));
  auto c = service.client();
  // 22-period runs of about 0.5-1 s; 4 coarse points, 1 seed, rounds of 2, at most 10 runs.
  const auto r =
      post_json(c, "/v1/onsets", R"({"base": )" + tiny_base + R"(, "gamma": {"from": 1.0, "to": 2.5, "points": 4},
                                              "seeds": 1, "runs_per_round": 2, "tolerance": 0.1, "budget": {"max_runs": 10}})");
  REQUIRE(r);
  REQUIRE(r->status == 201);
  const json created = body_of(r);
  const std::string id = created["id"];
  CHECK(r->get_header_value("Location") == "/v1/onsets/" + id);
  CHECK(created["spec"]["gamma"] == json({{"from", 1.0}, {"to", 2.5}, {"points", 4}}));
  CHECK(created["spec"]["base"]["periods_measure"] == 20);
  CHECK(created["spec"]["method"] == "hinge_J2_window");
  CHECK(created["spec"]["max_length"] == 4);
  CHECK(created["progress"]["runs_total"] == 4);
  CHECK(created["progress"]["rounds"] == 1);

  const json done = wait_onset(c, id, {"succeeded", "failed", "cancelled"});
  REQUIRE(done["state"] == "succeeded");
  const std::string stop = done["outcome"]["stop"];
  CHECK((stop == "tolerance" || stop == "budget" || stop == "no_onset"));
  CHECK(done["outcome"]["converged"] == (stop == "tolerance"));
  const int runs = done["progress"]["runs_total"];
  CHECK(runs <= 10);
  CHECK(done["progress"]["runs_finished"] == runs);
  // One history entry per round, the last one the stop; every other entry
  // placed the runs of the next round.
  const json& history = done["history"];
  REQUIRE(history.size() == done["progress"]["rounds"].get<std::size_t>());
  int placed = 4;
  for (std::size_t i = 0; i < history.size(); ++i) {
    CHECK(history[i]["round"] == i + 1);
    CHECK(history[i]["stop"].is_null() == (i + 1 < history.size()));
    for (const json& p : history[i]["next"]) placed += p["runs"].get<int>();
  }
  CHECK(placed == runs);
  if (stop == "budget") CHECK(runs == 10);
  // The points hold every run, each an ordinary job of the study.
  int in_points = 0;
  for (const json& p : done["points"]) {
    CHECK(p["J2_corrected"]["count"] == p["jobs"].size());
    for (const json& job : p["jobs"]) {
      const std::optional<store::Job> stored = service.store().get_job(job.get<std::string>());
      REQUIRE(stored);
      CHECK(stored->onset_id == id);
      CHECK(json::parse(stored->params_json)["gamma"] == p["gamma"]);
      CHECK(body_of(c.Get(("/v1/jobs/" + job.get<std::string>()).c_str()))["onset_id"] == id);
      ++in_points;
    }
  }
  CHECK(in_points == runs);
  CHECK(done["gamma_c"] == history.back()["gamma_c"]);
  CHECK(done["gamma_c"]["method"] == "hinge_J2_window");
  // The first round has no previous estimate to be stable against.
  CHECK(history[0]["gamma_c"]["stable"] == false);
  const json list = body_of(c.Get("/v1/onsets?limit=1"));
  REQUIRE(list["onsets"].size() == 1);
  CHECK(list["onsets"][0]["id"] == id);
  CHECK(!list["onsets"][0].contains("points"));
}

TEST_CASE("cancelling an onset study cancels its runs and places no further round") {
  test::TempDir dir;
  test::Service service(dir.file("jobs.db"), {.workers = 1});
  auto c = service.client();
  // 400-period runs: several seconds each, so the first is still running.
  const auto r =
      post_json(c, "/v1/onsets",
                R"({"base": {"periods_transient": 10, "periods_measure": 400}, "gamma": {"from": 1.0, "to": 2.0}})");
  REQUIRE(r->status == 201);
  const std::string id = body_of(r)["id"];
  const json cancelled = body_of(post_json(c, "/v1/onsets/" + id + ":cancel", ""));
  CHECK(cancelled["cancel_requested"] == true);
  const json done = wait_onset(c, id, {"cancelled"}, 60);
  CHECK(done["progress"]["rounds"] == 1);
  CHECK(done["progress"]["runs_by_state"]["cancelled"] == 12);
  CHECK(done["history"].empty());
  CHECK(api::advance_onsets(service.store(), id) == 0);
  CHECK(service.store().get_onset(id)->rounds == 1);
}

TEST_CASE("an onset study resumes after a restart: the next round is decided from the stored results") {
  test::TempDir dir;
  const std::string db = test_db(dir);
  std::string id;
  std::vector<std::string> first_round;
  {
    // An API node only: the coarse round waits in the queue.
    test::Service api_node(db, {.workers = 0});
    auto c = api_node.client();
    const auto r =
        post_json(c, "/v1/onsets", R"({"base": )" + tiny_base + R"(, "gamma": {"from": 1.0, "to": 2.5, "points": 3},
                                                "seeds": 1, "runs_per_round": 1, "tolerance": 0.001, "budget": {"max_runs": 5}})");
    REQUIRE(r->status == 201);
    id = body_of(r)["id"];
    // Its runs finish as a worker elsewhere would finish them, with results
    // of a hinge (J2_corrected 0, 0.3, 1.5 at Gamma 1.0, 1.75, 2.5: the kink
    // at 1.5625), and that node stops before it decides the next round.
    store::JobStore& store = api_node.store();
    for (int i = 0; i < 3; ++i) {
      const std::optional<store::Job> job = store.claim_next(store::now_ms(), "elsewhere");
      REQUIRE(job);
      REQUIRE(job->onset_id == id);
      first_round.push_back(job->id);
      const double gamma = json::parse(job->params_json)["gamma"];
      const json result = {{"J2_corrected", gamma > 2     ? 1.5
                                            : gamma > 1.5 ? 0.3
                                                          : 0.0},
                           {"J2_corrected_stderr", 0.05},
                           {"J", 1.0},
                           {"steps", 1000}};
      REQUIRE(store.finish_job(store::lease_of(*job), store::JobState::succeeded, store::now_ms(), result.dump(),
                               std::nullopt, {}));
    }
    CHECK(body_of(c.Get(("/v1/onsets/" + id).c_str()))["progress"]["rounds"] == 1);
  }
  // The restarted service decides round 2 from the three stored results at
  // once, with no run of its own finishing, and runs the study to its budget.
  test::Service restarted(db);
  auto c = restarted.client();
  const json done = wait_onset(c, id, {"succeeded", "failed"});
  REQUIRE(done["state"] == "succeeded");
  CHECK(done["outcome"]["stop"] == "budget");
  CHECK(done["progress"]["runs_total"] == 5);
  REQUIRE(done["history"].size() >= 2);
  const json& decided = done["history"][0];
  CHECK(decided["round"] == 1);
  CHECK(decided["runs"] == 3);
  // The round went next to the kink of the stored results: its band from
  // errors of 0.05 is a few hundredths wide.
  REQUIRE(decided["next"].size() == 1);
  CHECK(decided["gamma_c"]["value"].get<double>() == doctest::Approx(1.5625).epsilon(1e-6));
  CHECK(std::abs(decided["next"][0]["gamma"].get<double>() - 1.5625) < 0.1);
  for (const std::string& child : first_round)
    CHECK(restarted.store().get_job(child)->state == store::JobState::succeeded);
}
