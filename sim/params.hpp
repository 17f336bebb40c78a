#pragma once
// Every input of a run, its defaults, its validation and the quantities
// derived from it, in one place (docs/model.md). The CLI, the API and the tests
// all go through this file.
//
// Units (docs/model.md): particle mass m = 1, gravity g = 1, lengths in the same
// unit as the diameter d (the paper uses d = 2).

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace grainflow::sim {

enum class Integrator { verlet, euler };
std::string_view to_string(Integrator);

// The disks' diameters d_i (docs/model.md, "Sizes, masses and the start"). d
// is their number mean in every distribution: mono, d_i = d; uniform, d_i
// uniform in d (1 - size_dispersity, 1 + size_dispersity); bidisperse,
// round(small_fraction N) disks of d_s and the rest of size_ratio d_s, with
// d_s = d / (small_fraction + (1 - small_fraction) size_ratio).
enum class SizeDistribution { mono, uniform, bidisperse };
std::string_view to_string(SizeDistribution);
// The mass rule: unit, m_i = 1 for every disk (k and eta then mean the same
// e and t_col for every pair); area, m_i = (d_i / d)^2.
enum class MassRule { unit, area };
std::string_view to_string(MassRule);
// lattice: the loose square lattice; random: random sequential deposition
// from above. Both then settle the same way.
enum class InitialState { lattice, random };
std::string_view to_string(InitialState);

// Optional fields have defaults that depend on other fields; with_defaults()
// fills them in.
struct Params {
  int particles = 100;                   // N
  double width = 26;                     // W, between the side walls' inner faces
  double diameter = 2;                   // d
  std::optional<double> restitution;     // e, default 0.9
  std::optional<double> collision_time;  // t_col, default 0.1
  std::optional<double> stiffness;       // k, given together with damping instead of (e, t_col)
  std::optional<double> damping;         // eta
  double side_damping = 20;              // eta_w of the side walls (paper)
  std::optional<double> bottom_damping;  // eta_w of the bottom, default eta [choice]
  double amplitude = 1.1;                // b
  std::optional<double> gamma;           // Gamma = b omega0^2 / g, default 1.44
  std::optional<double> omega0;          // instead of gamma
  double gravity = 1;                    // g
  double alpha = 0.01;                   // largest displacement per step
  std::optional<double> dt_max;          // default t_col / 50 [choice]
  Integrator integrator = Integrator::verlet;
  int periods_transient = 200;  // docs/model.md: how these defaults were chosen
  int periods_measure = 400;    // M, the number of averaged intervals
  int snapshot_every = 10;      // K periods between snapshots; 0: settled state only
  std::uint64_t seed = 1;
  // Threads that step one run. The forces are summed in the same order for
  // any count (sim/contact.hpp), so the results are the same bits.
  int threads = 1;
  // Every this many periods the run puts its particles in id order and
  // rebuilds its neighbour list, so that its state is a function of the
  // particles alone, and offers a checkpoint: a run resumed from one gives
  // bit-identical results. 0: never.
  int checkpoint_every = 20;
  // The start [choice]: a square lattice of this spacing, random velocities
  // uniform in [-initial_speed, initial_speed] per component, settled until
  // the kinetic energy per particle is below settle_energy or settle_time_max
  // has passed.
  double lattice_spacing = 2.2;
  double initial_speed = 0.1;
  double settle_energy = 1e-6;
  double settle_time_max = 300;
  // Sizes, masses and the start (docs/model.md); the defaults are the
  // specification's monodisperse bed of unit masses on a lattice.
  SizeDistribution size_distribution = SizeDistribution::mono;
  double size_dispersity = 0;   // uniform: the half-width of d_i / d
  double size_ratio = 1.2;      // bidisperse: d_large / d_small
  double small_fraction = 0.5;  // bidisperse: the number fraction of small disks
  MassRule mass = MassRule::unit;
  InitialState initial_state = InitialState::lattice;
};

inline constexpr int max_threads = 64;  // the range of Params::threads is [1, max_threads]
inline constexpr double default_restitution = 0.9;
inline constexpr double default_collision_time = 0.1;
inline constexpr double default_gamma = 1.44;
inline constexpr double dt_max_per_collision = 50;  // dt_max = t_col / 50 [choice]

struct FieldError {
  std::string field;    // the parameter's name, as in param_table()
  std::string message;  // what is wrong and the allowed range
};

// Every violated field, empty when the parameters are valid. Valid
// parameters stay valid with their defaults filled in (with_defaults), the
// form a job stores and its run validates again.
std::vector<FieldError> validate(const Params&);

// Appends the errors of fields not yet named in `into`: assign() keeps an
// out-of-range integer out of the struct, so validate() may then report
// other fields only.
void merge_errors(std::vector<FieldError>& into, const std::vector<FieldError>& more);

// Quantities derived from valid parameters (docs/model.md, "Particles and contacts"
// and "The vessel").
struct Derived {
  double k, eta;    // contact stiffness and damping
  double omega;     // sqrt(2k - eta^2), head-on collision frequency
  double e, t_col;  // restitution and collision time, both forms reported
  double eta_side, eta_bottom;
  double b, Gamma, omega0, T;
  double dt_max;
  int columns;  // cells across the vessel: floor(W/d)
  // The smallest and largest diameter the size distribution gives (both d
  // for mono): the neighbour list's cutoff is for d_max.
  double d_min, d_max;
  // The fewest time steps the run can take: its simulated time, settling
  // (at most settle_time_max) and vibration up to the last sample
  // t = 3T/4 + (periods_transient + periods_measure) T, over the largest
  // step dt_max. The speed limit alpha / max|v| only shortens steps.
  double min_steps;
};

// Precondition: validate(p) is empty.
Derived derive(const Params& p);

// bidisperse: the small diameter d_s, so that the number mean is d.
double small_diameter(const Params& p);

// The same run with every optional filled in from derive(), in the form the
// user chose: (restitution, collision_time) or (stiffness, damping); gamma or
// omega0. The result validates and derives to the same values.
Params with_defaults(const Params& p);

// --- the parameter table: names, types, help and ranges for the CLI and API

enum class ParamType { real, integer, text };

// A parameter's value as given by a user.
using ParamValue = std::variant<double, std::int64_t, std::string>;

// The allowed values of a number: an interval, each end closed or open.
struct ParamRange {
  double lo = 0, hi = 0;
  bool lo_open = false;
  bool hi_open = false;

  bool contains(double v) const;
  std::string text() const;  // "(0, 1000]", as validation messages quote it
};

// One row of the table. The default is the one a run uses: Params' member
// initialisers and derive()'s constants, read from with_defaults(Params{}).
struct ParamInfo {
  std::string_view name;  // JSON key; the CLI option is --name with '-' for '_'
  ParamType type;
  // nullopt where the default follows from other parameters; default_text
  // then says how ("from e, t_col").
  std::optional<ParamValue> default_value;
  std::string default_text;  // the default as the CLI and /v1/params show it
  std::string_view help;
  ParamRange range;                       // numbers only
  std::vector<std::string_view> choices;  // text only: the allowed values
};

const std::vector<ParamInfo>& param_table();
const ParamInfo* find_param(std::string_view name);

// Sets one parameter. Returns an error when the name is unknown or the value
// has the wrong type (an integer where a real is expected is accepted); range
// checks are validate()'s.
std::optional<FieldError> assign(Params& p, std::string_view name, const ParamValue& v);

// A parameter's value, nullopt for an optional that is not set.
std::optional<ParamValue> value_of(const Params& p, std::string_view name);

}  // namespace grainflow::sim
