#include "sim/params.hpp"

#include "support.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <numbers>

using namespace grainflow::sim;
namespace test = grainflow::test;

namespace {

bool names(const std::vector<FieldError>& errors, std::string_view field) {
  return std::any_of(errors.begin(), errors.end(), [&](const FieldError& e) { return e.field == field; });
}

}  // namespace

TEST_CASE("the defaults are valid and give the paper's contact constants") {
  const Params p;
  CHECK(validate(p).empty());
  const Derived d = derive(p);
  // docs/model.md: e = 0.9, t_col = 0.1  =>  eta = 1.05361, k = 494.04, rounded
  // there to half a unit of the last place given.
  CHECK(std::abs(d.eta - 1.05361) <= 0.5e-5);
  CHECK(std::abs(d.k - 494.04) <= 0.5e-2);
  // The derivations below are one or two floating-point operations each:
  // a few ulps, well within 1e-14.
  CHECK(d.omega == test::relative(std::numbers::pi / 0.1, 1e-14));
  CHECK(d.eta_bottom == d.eta);
  CHECK(d.eta_side == 20);
  CHECK(d.dt_max == test::relative(0.1 / 50, 1e-14));
  CHECK(d.columns == 13);
  // Gamma = b omega0^2 / g
  CHECK(d.b * d.omega0 * d.omega0 == test::relative(1.44, 1e-14));
  CHECK(d.T == test::relative(2 * std::numbers::pi / d.omega0, 1e-14));
}

TEST_CASE("stiffness and damping derive back to the restitution and collision time") {
  Params p;
  p.stiffness = 494.0352619674521;
  p.damping = 1.0536051565782627;
  REQUIRE(validate(p).empty());
  const Derived d = derive(p);
  // k and eta are the defaults' to 16 digits; exp, sqrt and a division
  // leave a few ulps.
  CHECK(d.e == test::relative(0.9, 1e-12));
  CHECK(d.t_col == test::relative(0.1, 1e-12));
}

TEST_CASE("omega0 may be given instead of gamma") {
  Params p;
  p.omega0 = 2.0;
  REQUIRE(validate(p).empty());
  CHECK(derive(p).Gamma == test::relative(1.1 * 4, 1e-14));  // b omega0^2, two multiplications
}

TEST_CASE("with_defaults fills every optional and derives to the same values") {
  Params p;
  p.gamma = 2.0;
  const Params q = with_defaults(p);
  REQUIRE(validate(q).empty());
  CHECK(q.restitution.has_value());
  CHECK(q.bottom_damping.has_value());
  CHECK(q.dt_max.has_value());
  CHECK(derive(q).k == derive(p).k);
  CHECK(derive(q).omega0 == derive(p).omega0);
}

TEST_CASE("every out-of-range field is reported by its name") {
  for (const ParamInfo& info : param_table()) {
    if (info.type == ParamType::text) continue;
    CAPTURE(info.name);
    Params p;
    // Far above every range; an integer field refuses it in assign().
    const auto err =
        assign(p, info.name, info.type == ParamType::integer ? ParamValue{std::int64_t(1) << 60} : ParamValue{1e300});
    std::vector<FieldError> errors;
    if (err) errors.push_back(*err);
    merge_errors(errors, validate(p));
    CHECK(names(errors, info.name));
  }
}

TEST_CASE("several bad fields are all reported, each with its allowed range") {
  Params p;
  p.width = -1;
  p.alpha = 0;
  p.restitution = 1.5;
  const auto errors = validate(p);
  CHECK(errors.size() == 3);
  CHECK(names(errors, "width"));
  CHECK(names(errors, "alpha"));
  CHECK(names(errors, "restitution"));
  for (const auto& e : errors) CHECK(e.message.find("must be in") != std::string::npos);
}

TEST_CASE("an unknown parameter and a wrong type are refused by assign") {
  Params p;
  CHECK(assign(p, "gamm", ParamValue{1.0})->field == "gamm");
  CHECK(assign(p, "particles", ParamValue{2.5})->message == "must be an integer");
  CHECK(assign(p, "integrator", ParamValue{std::string("rk4")})->field == "integrator");
  CHECK_FALSE(assign(p, "gamma", ParamValue{std::int64_t(2)}));
  CHECK(p.gamma == 2.0);
}

TEST_CASE("contact constants are given in one form only") {
  Params both;
  both.restitution = 0.8;
  both.stiffness = 100;
  both.damping = 1;
  CHECK(names(validate(both), "stiffness"));

  Params half;
  half.damping = 1;
  CHECK(names(validate(half), "stiffness"));

  Params overdamped;
  overdamped.stiffness = 1;
  overdamped.damping = 2;  // 4 >= 2 k
  CHECK(names(validate(overdamped), "damping"));
}

TEST_CASE("gamma and omega0 together are refused") {
  Params p;
  p.gamma = 1;
  p.omega0 = 1;
  CHECK(names(validate(p), "omega0"));
}

TEST_CASE("cross-field limits name the field that breaks them") {
  Params narrow;
  narrow.width = 1;  // below d = 2
  CHECK(names(validate(narrow), "width"));

  Params coarse;
  coarse.dt_max = 0.02;  // above t_col/10 = 0.01
  CHECK(names(validate(coarse), "dt_max"));

  Params sticky;
  sticky.side_damping = 600;  // 600 * 0.002 >= 1
  CHECK(names(validate(sticky), "side_damping"));

  Params dense;
  dense.lattice_spacing = 1.5;  // below d
  CHECK(names(validate(dense), "lattice_spacing"));
}

TEST_CASE("a default derived out of its range is refused at validation, not when the job runs") {
  // eta = -ln(0.9) / 1e-300 = 1.05e299 becomes the default bottom_damping,
  // whose range is [0, 1e6]; the run validates the filled-in form.
  Params p;
  p.collision_time = 1e-300;
  const auto errors = validate(p);
  CHECK(names(errors, "bottom_damping"));
  // k = 1e-3, eta = 0: t_col = pi / sqrt(2e-3) = 70.2, so dt_max = t_col/50 = 1.40 > 1.
  Params soft;
  soft.stiffness = 1e-3;
  soft.damping = 0;
  soft.side_damping = 0;  // so that no other check fails first
  CHECK(names(validate(soft), "dt_max"));
}

TEST_CASE("parameters that validate still validate with their defaults filled in") {
  std::vector<Params> cases(4);
  cases[1].collision_time = 1e-4;
  cases[1].bottom_damping = 0;
  cases[2].stiffness = 1e4;
  cases[2].damping = 10;
  cases[3].omega0 = 3;
  cases[3].restitution = 0.5;
  for (const Params& p : cases) {
    REQUIRE(validate(p).empty());
    CHECK(validate(with_defaults(p)).empty());
  }
}

TEST_CASE("min_steps is the simulated time over dt_max") {
  Params p;
  p.periods_transient = 10;
  p.periods_measure = 20;
  p.settle_time_max = 100;
  const Derived d = derive(p);
  // settling 100, then the samples up to 3T/4 + 30 T; dt_max = 0.1/50 = 0.002.
  CHECK(d.min_steps == doctest::Approx((100 + 30.75 * d.T) / 0.002));
  p.dt_max = 1e-300;
  CHECK(derive(p).min_steps > 1e300);
}

TEST_CASE("the size, mass and start parameters default to the specification's bed and name their choices") {
  const Params p;
  CHECK(p.size_distribution == SizeDistribution::mono);
  CHECK(p.mass == MassRule::unit);
  CHECK(p.initial_state == InitialState::lattice);
  CHECK(find_param("size_distribution")->choices == std::vector<std::string_view>{"mono", "uniform", "bidisperse"});
  CHECK(find_param("mass")->choices == std::vector<std::string_view>{"unit", "area"});
  CHECK(find_param("initial_state")->choices == std::vector<std::string_view>{"lattice", "random"});
  CHECK(std::get<std::string>(*find_param("size_distribution")->default_value) == "mono");
  const Derived d = derive(p);
  CHECK(d.d_min == 2);
  CHECK(d.d_max == 2);
  Params q;
  CHECK(assign(q, "mass", ParamValue{std::string("heavy")})->message == "must be one of: unit, area");
  CHECK_FALSE(assign(q, "initial_state", ParamValue{std::string("random")}));
  CHECK(q.initial_state == InitialState::random);
  CHECK(std::get<std::string>(*value_of(q, "initial_state")) == "random");
}

TEST_CASE("size_dispersity is refused unless the distribution is uniform") {
  Params p;
  p.size_dispersity = 0.1;
  CHECK(names(validate(p), "size_dispersity"));
}

TEST_CASE("the bidisperse diameters have the number mean d") {
  Params p;
  p.size_distribution = SizeDistribution::bidisperse;
  p.size_ratio = 1.2;
  p.small_fraction = 0.5;
  const double d_s = small_diameter(p);
  // f d_s + (1 - f) 1.2 d_s = d: d_s = 2 / 1.1, to rounding (a few ulps).
  CHECK(d_s == test::relative(2 / 1.1, 1e-15));
  CHECK(0.5 * d_s + 0.5 * 1.2 * d_s == test::relative(2.0, 1e-15));
  CHECK(derive(p).d_max == test::relative(2.4 / 1.1, 1e-15));
}
