#include "sim/params.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <functional>
#include <limits>
#include <sstream>
#include <tuple>
#include <utility>

namespace grainflow::sim {

namespace {

// The names of a text parameter's values, in the order of the enum's values.
const std::vector<std::string_view>& names(Integrator) {
  static const std::vector<std::string_view> v{"verlet", "euler"};
  return v;
}
const std::vector<std::string_view>& names(SizeDistribution) {
  static const std::vector<std::string_view> v{"mono", "uniform", "bidisperse"};
  return v;
}
const std::vector<std::string_view>& names(MassRule) {
  static const std::vector<std::string_view> v{"unit", "area"};
  return v;
}
const std::vector<std::string_view>& names(InitialState) {
  static const std::vector<std::string_view> v{"lattice", "random"};
  return v;
}

template <class E>
std::optional<E> parse(std::string_view s) {
  const auto& v = names(E{});
  const auto it = std::find(v.begin(), v.end(), s);
  if (it == v.end()) return std::nullopt;
  return E(it - v.begin());
}

template <class E>
std::string_view name_of(E e) {
  return names(e)[std::size_t(e)];
}

}  // namespace

std::string_view to_string(Integrator i) { return name_of(i); }
std::string_view to_string(SizeDistribution s) { return name_of(s); }
std::string_view to_string(MassRule m) { return name_of(m); }
std::string_view to_string(InitialState s) { return name_of(s); }

namespace {

// The flow field has W/d columns; beyond this it would not fit in memory.
constexpr double max_columns = 1e6;

// Seeds stay below 2^53 so that every JSON client reads them back exactly.
constexpr std::int64_t max_seed = (std::int64_t{1} << 53) - 1;

std::string fmt(double v) {
  std::ostringstream s;
  s.precision(12);
  s << v;
  return s.str();
}

using Field =
    std::variant<int Params::*, std::uint64_t Params::*, double Params::*, std::optional<double> Params::*,
                 Integrator Params::*, SizeDistribution Params::*, MassRule Params::*, InitialState Params::*>;

template <class T>
constexpr bool is_choice = std::is_enum_v<T>;

// A text parameter's allowed values.
std::vector<std::string_view> choices(const Field& f) {
  return std::visit(
      [](auto member) -> std::vector<std::string_view> {
        using T = std::decay_t<decltype(Params{}.*member)>;
        if constexpr (is_choice<T>) return names(T{});
        else return {};
      },
      f);
}

std::string joined(const std::vector<std::string_view>& v) {
  std::string s;
  for (std::string_view x : v) s += (s.empty() ? "" : ", ") + std::string(x);
  return s;
}

struct Entry {
  std::string_view name;
  ParamType type;
  std::string_view help;
  Field field;
  ParamRange range;  // unused for text parameters
  // How the default follows from other parameters; empty where it is a value.
  std::string_view derived_default = {};
};

const std::vector<Entry>& entries() {
  static const std::string dt_max_default = "t_col/" + fmt(dt_max_per_collision);
  static const std::vector<Entry> table = {
      {"particles", ParamType::integer, "number of disks N", &Params::particles, {1, 1'000'000}},
      {"width", ParamType::real, "vessel width W between the side walls", &Params::width, {0, 1e6, true}},
      {"diameter", ParamType::real, "disk diameter d", &Params::diameter, {0, 1e3, true}},
      {"restitution",
       ParamType::real,
       "restitution coefficient e of a head-on collision",
       &Params::restitution,
       {0, 1, true}},
      {"collision_time",
       ParamType::real,
       "duration t_col of a head-on collision",
       &Params::collision_time,
       {0, 10, true}},
      {"stiffness",
       ParamType::real,
       "contact stiffness k (give with damping, instead of restitution and collision_time)",
       &Params::stiffness,
       {0, 1e12, true},
       "from e, t_col"},
      {"damping",
       ParamType::real,
       "contact damping eta (give with stiffness)",
       &Params::damping,
       {0, 1e6},
       "from e, t_col"},
      {"side_damping", ParamType::real, "damping eta_w of the side walls", &Params::side_damping, {0, 1e6}},
      {"bottom_damping", ParamType::real, "damping eta_w of the bottom", &Params::bottom_damping, {0, 1e6}, "eta"},
      {"amplitude", ParamType::real, "vibration amplitude b", &Params::amplitude, {0, 1e3, true}},
      {"gamma", ParamType::real, "dimensionless acceleration Gamma = b omega0^2 / g", &Params::gamma, {0, 1e3, true}},
      {"omega0",
       ParamType::real,
       "angular frequency of the vibration (instead of gamma)",
       &Params::omega0,
       {0, 1e4, true},
       "from gamma"},
      {"gravity", ParamType::real, "gravitational acceleration g", &Params::gravity, {0, 1e3}},
      {"alpha", ParamType::real, "largest displacement of any particle in one step", &Params::alpha, {0, 10, true}},
      {"dt_max", ParamType::real, "largest time step", &Params::dt_max, {0, 1, true}, dt_max_default},
      {"integrator", ParamType::text, "time integrator: verlet or euler", &Params::integrator, {}},
      {"periods_transient",
       ParamType::integer,
       "vibration periods before measuring",
       &Params::periods_transient,
       {0, 100'000}},
      {"periods_measure",
       ParamType::integer,
       "measured intervals M (one period each)",
       &Params::periods_measure,
       {1, 100'000}},
      {"snapshot_every",
       ParamType::integer,
       "periods between snapshots at the sampling phase; 0 keeps the settled state only",
       &Params::snapshot_every,
       {0, 100'000}},
      {"seed", ParamType::integer, "seed of the initial random velocities", &Params::seed, {0, double(max_seed)}},
      {"threads",
       ParamType::integer,
       "threads that step the run (worth it from N ~ 1e4); the results are the same bits for any count",
       &Params::threads,
       {1, max_threads}},
      {"checkpoint_every",
       ParamType::integer,
       "periods between checkpoints a run can resume from bit-identically; 0: none",
       &Params::checkpoint_every,
       {0, 100'000}},
      {"lattice_spacing",
       ParamType::real,
       "spacing of the initial square lattice",
       &Params::lattice_spacing,
       {0, 1e3, true}},
      {"initial_speed", ParamType::real, "largest initial velocity component", &Params::initial_speed, {0, 1e3}},
      {"settle_energy",
       ParamType::real,
       "settling ends when the kinetic energy per particle is below this",
       &Params::settle_energy,
       {0, 1e3}},
      {"settle_time_max", ParamType::real, "longest settling time", &Params::settle_time_max, {0, 1e6}},
      {"size_distribution",
       ParamType::text,
       "disk diameters: mono (all d), uniform (in d (1 - size_dispersity, 1 + size_dispersity)) or bidisperse "
       "(size_ratio, small_fraction); d is their number mean, drawn from a stream of the seed of their own",
       &Params::size_distribution,
       {}},
      {"size_dispersity",
       ParamType::real,
       "uniform: the half-width of d_i / d (0.5 allows a diameter ratio of 3)",
       &Params::size_dispersity,
       {0, 0.5}},
      {"size_ratio",
       ParamType::real,
       "bidisperse: the large to small diameter ratio (the number mean stays d)",
       &Params::size_ratio,
       {1, 3}},
      {"small_fraction",
       ParamType::real,
       "bidisperse: the number fraction of small disks, rounded to whole disks",
       &Params::small_fraction,
       {0, 1}},
      {"mass",
       ParamType::text,
       "disk masses: unit (1 each: every pair has e and t_col) or area (m_i = (d_i/d)^2: e and t_col "
       "follow from the pair's reduced mass)",
       &Params::mass,
       {}},
      {"initial_state",
       ParamType::text,
       "the start before settling: lattice (a loose square lattice) or random (random sequential deposition "
       "from above)",
       &Params::initial_state,
       {}},
  };
  return table;
}

const Entry* find_entry(std::string_view name) {
  for (const Entry& e : entries())
    if (e.name == name) return &e;
  return nullptr;
}

std::optional<double> numeric(const Params& p, const Field& f) {
  return std::visit(
      [&](auto member) -> std::optional<double> {
        using T = std::decay_t<decltype(p.*member)>;
        if constexpr (std::is_same_v<T, std::optional<double>>) return p.*member;
        else if constexpr (is_choice<T>) return std::nullopt;
        else return double(p.*member);
      },
      f);
}

}  // namespace

bool ParamRange::contains(double v) const { return (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi); }

std::string ParamRange::text() const {
  std::ostringstream s;
  s.precision(12);
  s << (lo_open ? "(" : "[") << lo << ", " << hi << (hi_open ? ")" : "]");
  return s.str();
}

const std::vector<ParamInfo>& param_table() {
  static const std::vector<ParamInfo> infos = [] {
    const Params defaults = with_defaults(Params{});
    std::vector<ParamInfo> v;
    for (const Entry& e : entries()) {
      ParamInfo info{e.name, e.type, std::nullopt, std::string(e.derived_default), e.help, e.range, {}};
      if (e.type == ParamType::text) info.choices = choices(e.field);
      if (e.derived_default.empty()) {
        info.default_value = value_of(defaults, e.name);
        info.default_text = std::visit(
            [](const auto& x) {
              using T = std::decay_t<decltype(x)>;
              if constexpr (std::is_same_v<T, std::string>) return x;
              else if constexpr (std::is_same_v<T, double>) return fmt(x);
              else return std::to_string(x);
            },
            *info.default_value);
      }
      v.push_back(std::move(info));
    }
    return v;
  }();
  return infos;
}

const ParamInfo* find_param(std::string_view name) {
  for (const ParamInfo& info : param_table())
    if (info.name == name) return &info;
  return nullptr;
}

std::optional<FieldError> assign(Params& p, std::string_view name, const ParamValue& v) {
  const Entry* e = find_entry(name);
  if (!e) return FieldError{std::string(name), "unknown parameter"};
  const std::string field(name);
  switch (e->type) {
    case ParamType::text: {
      const auto* s = std::get_if<std::string>(&v);
      bool parsed = false;
      std::visit(
          [&](auto member) {
            using T = std::decay_t<decltype(p.*member)>;
            if constexpr (is_choice<T>) {
              const auto value = s ? parse<T>(*s) : std::nullopt;
              if (value) p.*member = *value;
              parsed = value.has_value();
            }
          },
          e->field);
      if (!parsed) return FieldError{field, "must be one of: " + joined(choices(e->field))};
      return std::nullopt;
    }
    case ParamType::integer: {
      const auto* i = std::get_if<std::int64_t>(&v);
      if (!i) return FieldError{field, "must be an integer"};
      // The struct's integer fields are narrower than the value given, so the
      // range is checked before the value is stored.
      if (!e->range.contains(double(*i)))
        return FieldError{field, "must be in " + e->range.text() + ", got " + std::to_string(*i)};
      std::visit(
          [&](auto member) {
            using T = std::decay_t<decltype(p.*member)>;
            if constexpr (std::is_same_v<T, int> || std::is_same_v<T, std::uint64_t>) p.*member = T(*i);
          },
          e->field);
      return std::nullopt;
    }
    case ParamType::real: {
      double d;
      if (const auto* x = std::get_if<double>(&v)) d = *x;
      else if (const auto* i = std::get_if<std::int64_t>(&v)) d = double(*i);
      else return FieldError{field, "must be a number"};
      std::visit(
          [&](auto member) {
            using T = std::decay_t<decltype(p.*member)>;
            if constexpr (std::is_same_v<T, double> || std::is_same_v<T, std::optional<double>>) p.*member = d;
          },
          e->field);
      return std::nullopt;
    }
  }
  return std::nullopt;
}

std::optional<ParamValue> value_of(const Params& p, std::string_view name) {
  const Entry* e = find_entry(name);
  if (!e) return std::nullopt;
  if (e->type == ParamType::text)
    return std::visit(
        [&](auto member) -> ParamValue {
          using T = std::decay_t<decltype(p.*member)>;
          if constexpr (is_choice<T>) return std::string(to_string(p.*member));
          else return std::string();
        },
        e->field);
  auto v = numeric(p, e->field);
  if (!v) return std::nullopt;
  if (e->type == ParamType::integer) return std::int64_t(*v);
  return *v;
}

namespace {

// The smallest and largest diameter of the distribution.
std::pair<double, double> diameter_range(const Params& p) {
  switch (p.size_distribution) {
    case SizeDistribution::uniform: return {p.diameter * (1 - p.size_dispersity), p.diameter * (1 + p.size_dispersity)};
    case SizeDistribution::bidisperse: {
      const double d_s = small_diameter(p);
      return {d_s, p.size_ratio * d_s};
    }
    case SizeDistribution::mono: break;
  }
  return {p.diameter, p.diameter};
}

std::vector<FieldError> check(const Params& p) {
  std::vector<FieldError> errors;
  auto fail = [&](std::string_view field, std::string message) {
    errors.push_back({std::string(field), std::move(message)});
  };

  for (const Entry& e : entries()) {
    if (e.type == ParamType::text) continue;
    auto v = numeric(p, e.field);
    if (!v) continue;
    if (!std::isfinite(*v) || !e.range.contains(*v)) fail(e.name, "must be in " + e.range.text() + ", got " + fmt(*v));
  }
  if (!errors.empty()) return errors;  // the cross-field checks below assume sane values

  const bool contact_direct = p.stiffness || p.damping;
  if (contact_direct && (p.restitution || p.collision_time))
    fail(p.stiffness ? "stiffness" : "damping",
         "give either restitution and collision_time or stiffness and damping, not both");
  else if (contact_direct && !p.stiffness) fail("stiffness", "is required together with damping");
  else if (contact_direct && !p.damping) fail("damping", "is required together with stiffness");
  else if (contact_direct && *p.damping * *p.damping >= 2 * *p.stiffness)
    fail("damping", "must satisfy damping^2 < 2 stiffness (an underdamped contact), got " + fmt(*p.damping) +
                        " with stiffness " + fmt(*p.stiffness));
  if (p.gamma && p.omega0) fail("omega0", "give either gamma or omega0, not both");
  if (p.gravity == 0 && !p.omega0)
    fail("omega0", "is required when gravity is 0 (Gamma = b omega0^2 / g is then undefined)");
  if (p.size_dispersity > 0 && p.size_distribution != SizeDistribution::uniform)
    fail("size_dispersity", "applies to size_distribution uniform only, got " + fmt(p.size_dispersity) + " with " +
                                std::string(to_string(p.size_distribution)));
  const double d_max = diameter_range(p).second;
  if (p.width < d_max) fail("width", "must be at least the largest diameter " + fmt(d_max) + ", got " + fmt(p.width));
  else if (p.width / p.diameter > max_columns)
    fail("width", "must be at most " + fmt(max_columns) + " diameters (the flow field's columns), got " +
                      fmt(p.width / p.diameter));
  if (p.initial_state == InitialState::lattice && p.lattice_spacing < d_max)
    fail("lattice_spacing", "must be at least the largest diameter " + fmt(d_max) + ", got " + fmt(p.lattice_spacing));
  if (!errors.empty()) return errors;

  const Derived d = derive(p);
  if (d.dt_max > d.t_col / 10)
    fail("dt_max", "must be at most t_col/10 = " + fmt(d.t_col / 10) +
                       " so that a contact spans at least 10 steps, got " + fmt(d.dt_max));
  // An explicit step damps a velocity by eta_w dt per step; past 1 it overshoots.
  if (d.eta_side * d.dt_max >= 1)
    fail("side_damping", "must be below 1/dt_max = " + fmt(1 / d.dt_max) + ", got " + fmt(d.eta_side));
  if (d.eta_bottom * d.dt_max >= 1)
    fail("bottom_damping", "must be below 1/dt_max = " + fmt(1 / d.dt_max) + ", got " + fmt(d.eta_bottom));
  return errors;
}

}  // namespace

std::vector<FieldError> validate(const Params& p) {
  std::vector<FieldError> errors = check(p);
  if (!errors.empty()) return errors;
  // A default derived from other fields has a range of its own, checked when
  // the stored form runs: {"collision_time": 1e-300} gives bottom_damping
  // eta = -ln(e)/t_col = 1e299. Checked here by the same code, so that no
  // accepted job fails validation later.
  for (FieldError& e : check(with_defaults(p))) {
    e.message += " (its default, derived from the other parameters)";
    errors.push_back(std::move(e));
  }
  return errors;
}

void merge_errors(std::vector<FieldError>& into, const std::vector<FieldError>& more) {
  for (const FieldError& e : more) {
    const bool named = std::any_of(into.begin(), into.end(), [&](const FieldError& f) { return f.field == e.field; });
    if (!named) into.push_back(e);
  }
}

double small_diameter(const Params& p) {
  // The number mean f d_s + (1 - f) size_ratio d_s is d.
  return p.diameter / (p.small_fraction + (1 - p.small_fraction) * p.size_ratio);
}

Derived derive(const Params& p) {
  Derived d{};
  // docs/model.md: omega = sqrt(2k - eta^2), t_col = pi/omega, e = exp(-eta pi/omega)
  //   =>  eta = -ln(e)/t_col,  k = (omega^2 + eta^2)/2,  omega = pi/t_col
  if (p.stiffness && p.damping) {
    d.k = *p.stiffness;
    d.eta = *p.damping;
    d.omega = std::sqrt(2 * d.k - d.eta * d.eta);
    d.t_col = std::numbers::pi / d.omega;
    d.e = std::exp(-d.eta * std::numbers::pi / d.omega);
  } else {
    d.e = p.restitution.value_or(default_restitution);
    d.t_col = p.collision_time.value_or(default_collision_time);
    d.omega = std::numbers::pi / d.t_col;
    d.eta = -std::log(d.e) / d.t_col;
    d.k = (d.omega * d.omega + d.eta * d.eta) / 2;
  }
  d.eta_side = p.side_damping;
  d.eta_bottom = p.bottom_damping.value_or(d.eta);
  // Gamma = b omega0^2 / g; with g = 0 only omega0 is meaningful.
  d.b = p.amplitude;
  if (p.omega0) {
    d.omega0 = *p.omega0;
    d.Gamma = p.gravity > 0 ? d.b * d.omega0 * d.omega0 / p.gravity : std::numeric_limits<double>::infinity();
  } else {
    d.Gamma = p.gamma.value_or(default_gamma);
    d.omega0 = std::sqrt(d.Gamma * p.gravity / d.b);
  }
  d.T = d.omega0 > 0 ? 2 * std::numbers::pi / d.omega0 : std::numeric_limits<double>::infinity();
  d.dt_max = p.dt_max.value_or(d.t_col / dt_max_per_collision);
  d.columns = std::max(1, int(std::floor(p.width / p.diameter)));
  std::tie(d.d_min, d.d_max) = diameter_range(p);
  const double periods = double(p.periods_transient) + p.periods_measure;
  d.min_steps = (p.settle_time_max + (0.75 + periods) * d.T) / d.dt_max;
  return d;
}

Params with_defaults(const Params& p) {
  const Derived d = derive(p);
  Params q = p;
  if (!(p.stiffness || p.damping)) {
    q.restitution = d.e;
    q.collision_time = d.t_col;
  }
  if (!p.omega0) q.gamma = d.Gamma;
  q.bottom_damping = d.eta_bottom;
  q.dt_max = d.dt_max;
  return q;
}

}  // namespace grainflow::sim
