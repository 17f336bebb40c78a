#include "sim/run.hpp"

#include "sim/integrator.hpp"
#include "sim/order.hpp"
#include "sim/statistics.hpp"
#include "sim/surface.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <sstream>
#include <stdexcept>

namespace grainflow::sim {

namespace {

// Uniform in [-1, 1) from the top 53 bits, the same on every platform
// (std::uniform_real_distribution is not).
double symmetric_unit(std::mt19937_64& rng) { return double(rng() >> 11) * 0x1.0p-52 - 1.0; }

bool stopped(const std::atomic<bool>* cancel) { return cancel && cancel->load(std::memory_order_relaxed); }

// The stop check asked after every step: it looks at the cancel flag and
// the clock every `stride` steps, about 65,536 particle-steps (under a
// millisecond at ~1e8 particle-steps/s, docs/performance.md), so that the
// check costs nothing measurable and a stop is seen within milliseconds.
class Watch {
 public:
  Watch(const RunControl& control, int particles)
      : control_(control), stride_(std::max(1, 65536 / std::max(1, particles))) {}

  bool operator()() {
    if (++count_ < stride_) return false;
    count_ = 0;
    if (control_.on_tick) {
      const auto now = std::chrono::steady_clock::now();
      if (now - last_tick_ >= tick_interval) {
        last_tick_ = now;
        control_.on_tick();
      }
    }
    return stopped(control_.cancel);
  }

 private:
  const RunControl& control_;
  int stride_;
  int count_ = 0;
  std::chrono::steady_clock::time_point last_tick_ = std::chrono::steady_clock::now();
};

// A particle outside the vessel by more than a diameter, or a non-finite
// value, means the explicit step has gone unstable.
void check_stable(const System& s) {
  const Particles& p = s.p;
  const double yb = s.vessel.bottom_y(s.t), d = s.contact.d;
  for (int i = 0; i < p.size(); ++i) {
    const bool finite =
        std::isfinite(p.x[i]) && std::isfinite(p.y[i]) && std::isfinite(p.v[2 * i]) && std::isfinite(p.v[2 * i + 1]);
    const bool inside = p.x[i] > -d && p.x[i] < s.vessel.W + d && p.y[i] > yb - d;
    if (!finite || !inside) {
      std::ostringstream m;
      m << "the integration became unstable at t = " << s.t << ": particle " << p.id[std::size_t(i)] << " is at ("
        << p.x[i] << ", " << p.y[i] << ") with velocity (" << p.v[2 * i] << ", " << p.v[2 * i + 1]
        << "); try a smaller dt_max or alpha";
      throw std::runtime_error(m.str());
    }
  }
}

CellSample cells(const System& s, int columns) {
  CellSample c(std::size_t(s.p.size()));
  const double yb = s.vessel.bottom_y(s.t);
  for (int i = 0; i < s.p.size(); ++i)
    c[std::size_t(s.p.id[std::size_t(i)])] = cell_of(s.p.x[i], s.p.y[i] - yb, s.contact.d, columns);
  return c;
}

// The state at a sample in id order, and its psi_6 (in id order, so that
// its sums do not depend on the slot order): made once per sample, for the
// psi_6 sums and the snapshot alike.
struct Sample {
  Particles p;
  BondOrder order;
};

Sample sample_of(const System& s) {
  Particles p = by_id(s.p);
  const auto span = [](const Eigen::ArrayXd& a) { return std::span<const double>(a.data(), std::size_t(a.size())); };
  BondOrder order = bond_order(span(p.x), span(p.y), span(p.radius));
  return {std::move(p), std::move(order)};
}

// Positions and velocities: the accelerations are the integrator's, not the
// state a snapshot shows.
Snapshot snapshot(const System& s, Sample sample, int index, int period, double time) {
  const Particles& p = sample.p;
  const auto vec = [](const auto& a) { return std::vector<double>(a.begin(), a.end()); };
  return {index,
          period,
          time,
          s.vessel.bottom_y(s.t),
          vec(p.x),
          vec(p.y),
          vec(p.vx()),
          vec(p.vy()),
          vec(p.radius),
          sample.order.psi6,
          sample.order.psi6_global,
          std::move(sample.order.local)};
}

// Puts the slots in id order and forces a neighbour-list rebuild, so that
// what follows depends on the particles' state alone, not on the history of
// the slot order and the list: the run goes on identically whether it
// continues here or resumes from a checkpoint taken here.
void canonicalize(System& s) { s.neighbors.sort_by_id(s.p, s.pool.get()); }

Checkpoint checkpoint_of(const System& s, const RunResult& res, int period, const FlowAccumulator& flow,
                         const CellSample& last_cells, std::int64_t builds, const std::vector<double>& psi6_samples) {
  Checkpoint c;
  c.period = period;
  c.t = s.t;
  c.steps = s.steps;
  c.speed_limited_steps = s.speed_limited_steps;
  c.neighbor_builds = builds;
  c.settling_time = res.settling.time;
  c.settling_energy = res.settling.energy;
  c.settling_converged = res.settling.converged;
  c.settling_steps = res.settling.steps;
  c.surface_height = res.surface_height;
  c.Ybar = res.Ybar;
  c.snapshots = res.snapshots;
  c.particles = by_id(s.p);
  c.flow_sum = flow.sum();
  c.flow_intervals = flow.intervals();
  c.flow_blocks = flow.blocks();
  c.flow_open_block = flow.open_block();
  c.flow_block_periods = flow.block_periods();
  c.last_cells = last_cells;
  c.psi6_settled = res.psi6_settled;
  c.psi6_global_settled = res.psi6_global_settled;
  c.psi6_samples = psi6_samples;
  return c;
}

// The state of a canonical system (slots in id order) from a checkpoint.
void restore(System& s, const Checkpoint& c, const Params& prm) {
  const std::size_t n = std::size_t(prm.particles);
  bool by_id_order = c.particles.id.size() == n;
  for (std::size_t i = 0; by_id_order && i < n; ++i) by_id_order = c.particles.id[i] == std::int32_t(i);
  if (std::size_t(c.particles.size()) != n || !by_id_order || c.last_cells.size() != n || c.period < 0 ||
      c.period >= prm.periods_transient + prm.periods_measure || c.snapshots > snapshot_count(prm) ||
      !(c.particles.radius == s.p.radius).all())  // s: the run's start, its slots in id order
    throw std::invalid_argument("the checkpoint does not belong to a run with these parameters");
  s.p = c.particles;
  s.t = c.t;
  s.steps = c.steps;
  s.speed_limited_steps = c.speed_limited_steps;
  s.vessel.vibrating = true;
  s.neighbors.invalidate();
  // Velocity Verlet goes on with the accelerations of the step before, as
  // the uninterrupted run does; Euler computes its own.
  s.forces_current = prm.integrator == Integrator::verlet;
}

}  // namespace

namespace {

// The random streams of a seed: the velocities draw from
// std::mt19937_64(seed), as before sizes existed, and each other use from
// a generator of its own, seeded by std::seed_seq (portable: its algorithm
// is the standard's) with the seed and the use's number, so that a run's
// velocities do not change when only its sizes or its start do.
enum class Stream : std::uint32_t { sizes = 1, start = 2 };

std::mt19937_64 stream(std::uint64_t seed, Stream which) {
  std::seed_seq s{std::uint32_t(seed), std::uint32_t(seed >> 32), std::uint32_t(which)};
  return std::mt19937_64(s);
}

// Uniform in [0, n), n > 0 (the bias of the modulo is below n / 2^64).
std::size_t below(std::mt19937_64& rng, std::size_t n) { return std::size_t(rng() % n); }

// The loose square lattice [choice], spacing a >= d_max, centred between the
// walls, its first row one gap a - d_max above the bottom at rest at y = b.
void lattice_start(const Params& prm, const Derived& d, Particles& p) {
  const double a = prm.lattice_spacing;
  // Columns whose disks clear both walls, centred in the vessel.
  const int columns = std::max(1, int(std::floor((prm.width - d.d_max) / a)) + 1);
  const double x0 = (prm.width - (columns - 1) * a) / 2;
  const double y0 = d.b + d.d_max / 2 + (a - d.d_max);
  for (int i = 0; i < prm.particles; ++i) {
    p.x[i] = x0 + (i % columns) * a;
    p.y[i] = y0 + (i / columns) * a;
  }
}

// Random sequential (ballistic) deposition [choice]: disk by disk, in id
// order, at x uniform in [r_i, W - r_i] from the start stream, falling
// straight down until it first touches the bottom at rest (y = b) or a disk
// already placed, where it stays. Then the same settling as the lattice's.
// The placed disks are kept by column of width d_max, each column sorted by
// height: a disk can only land on disks of its own and the neighbouring
// columns, and on the highest of them but d_max.
void deposition_start(const Params& prm, const Derived& d, Particles& p) {
  std::mt19937_64 rng = stream(prm.seed, Stream::start);
  const double W = prm.width, w = d.d_max;
  const int columns = std::max(1, int(std::ceil(W / w)));
  std::vector<std::vector<std::pair<double, int>>> placed(static_cast<std::size_t>(columns));  // (y, id), by y
  for (int i = 0; i < prm.particles; ++i) {
    const double r = p.radius[i];
    const double u = 0.5 * (symmetric_unit(rng) + 1);  // [0, 1)
    const double x = r + u * (W - 2 * r);
    const int c = std::min(int(x / w), columns - 1);
    double y = d.b + r;
    for (int cc = std::max(0, c - 1); cc <= std::min(columns - 1, c + 1); ++cc) {
      const auto& col = placed[std::size_t(cc)];
      for (auto it = col.rbegin(); it != col.rend() && it->first + w > y; ++it) {
        const double reach = r + p.radius[it->second], dx = x - p.x[it->second];
        if (std::abs(dx) < reach) y = std::max(y, it->first + std::sqrt(reach * reach - dx * dx));
      }
    }
    p.x[i] = x;
    p.y[i] = y;
    auto& col = placed[std::size_t(c)];
    col.insert(std::upper_bound(col.begin(), col.end(), std::pair{y, i}), {y, i});
  }
}

}  // namespace

std::vector<double> diameters(const Params& prm) {
  const std::size_t n = std::size_t(prm.particles);
  std::vector<double> out(n, prm.diameter);
  std::mt19937_64 rng = stream(prm.seed, Stream::sizes);
  switch (prm.size_distribution) {
    case SizeDistribution::mono: break;
    case SizeDistribution::uniform:
      for (double& d_i : out) d_i = prm.diameter * (1 + prm.size_dispersity * symmetric_unit(rng));
      break;
    case SizeDistribution::bidisperse: {
      const double d_s = small_diameter(prm);
      const std::size_t small = std::size_t(std::llround(prm.small_fraction * double(n)));
      for (std::size_t i = 0; i < n; ++i) out[i] = i < small ? d_s : prm.size_ratio * d_s;
      for (std::size_t i = n; i > 1; --i) std::swap(out[i - 1], out[below(rng, i)]);  // Fisher-Yates
      break;
    }
  }
  return out;
}

System initial_system(const Params& prm, const Derived& d) {
  const bool sized = prm.size_distribution != SizeDistribution::mono;
  Particles p(prm.particles, prm.diameter / 2);
  if (sized) {
    const std::vector<double> d_i = diameters(prm);
    for (int i = 0; i < prm.particles; ++i) p.radius[i] = d_i[std::size_t(i)] / 2;
  }
  if (prm.initial_state == InitialState::lattice) lattice_start(prm, d, p);
  else deposition_start(prm, d, p);
  std::mt19937_64 rng(prm.seed);
  for (int i = 0; i < prm.particles; ++i) {
    p.v[2 * i] = prm.initial_speed * symmetric_unit(rng);
    p.v[2 * i + 1] = prm.initial_speed * symmetric_unit(rng);
  }
  System s(std::move(p), ContactLaw{d.k, d.eta, prm.diameter, sized}, Vessel{prm.width, d.b, d.omega0, false},
           WallLaw{d.k, prm.diameter / 2, d.eta_side, d.eta_bottom, sized}, prm.gravity);
  if (prm.mass == MassRule::area) s.mass_diameter = prm.diameter;
  s.set_threads(prm.threads);
  return s;
}

Settling settle(System& s, const Params& prm, const Derived& d, const std::function<bool()>& stop) {
  Settling out;
  const std::int64_t steps0 = s.steps;
  s.vessel.vibrating = false;
  s.t = 0;
  s.forces_current = false;
  double next_check = 1;  // stability, once per unit of time
  while (s.t < prm.settle_time_max) {
    const double dt = std::min(adaptive_dt(s, d.dt_max, prm.alpha), prm.settle_time_max - s.t);
    step(s, prm.integrator, dt);
    out.energy = s.kinetic_energy() / s.p.size();
    if (out.energy < prm.settle_energy) {
      out.converged = true;
      break;
    }
    if (s.t >= next_check) {
      next_check += 1;
      check_stable(s);
    }
    if (stop && stop()) break;
  }
  out.time = s.t;
  out.steps = s.steps - steps0;
  // y_b(0) = b and v_w(0) = 0: switching the drive on changes no force.
  s.t = 0;
  s.vessel.vibrating = true;
  s.forces_current = false;
  return out;
}

namespace {

// One run between its parts (sim::run): the system, the flow measured so
// far, and the bookkeeping of progress, stops and checkpoints.
class Runner {
 public:
  Runner(const Params& prm, const RunControl& control)
      : prm_(prm),
        control_(control),
        d_(derive(prm)),
        total_(prm.periods_transient + prm.periods_measure),
        watch_(control, prm.particles),
        s_(initial_system(prm, d_)),
        flow_(d_.columns) {
    res_.derived = d_;
  }
  Runner(const Runner&) = delete;
  Runner& operator=(const Runner&) = delete;

  // The start (docs/model.md, start and static state): the bed settles, h_s and
  // Ybar are measured on it, and it is the first snapshot. false when a stop
  // ended the settling.
  bool settle() {
    res_.settling = sim::settle(s_, prm_, d_, [this] { return stop_step(); });
    if (stopped(control_.cancel)) return false;
    res_.surface_height = surface_height(s_.p, s_.vessel.bottom_y(0), prm_.diameter, d_.columns);
    res_.Ybar = surface_row(res_.surface_height, prm_.diameter);
    Sample settled = sample_of(s_);
    res_.psi6_settled = settled.order.psi6;
    res_.psi6_global_settled = settled.order.psi6_global;
    if (control_.on_snapshot) control_.on_snapshot(snapshot(s_, std::move(settled), res_.snapshots, -1, 0));
    ++res_.snapshots;
    report(0);
    return true;
  }

  // Instead of settle: the state at a checkpoint.
  void resume(const Checkpoint& cp) {
    restore(s_, cp, prm_);
    res_.settling = {cp.settling_time, cp.settling_energy, cp.settling_converged, cp.settling_steps};
    res_.surface_height = cp.surface_height;
    res_.Ybar = cp.Ybar;
    res_.snapshots = cp.snapshots;
    res_.psi6_settled = cp.psi6_settled;
    res_.psi6_global_settled = cp.psi6_global_settled;
    psi6_samples_ = cp.psi6_samples;
    flow_.restore(cp.flow_sum, cp.flow_intervals, cp.flow_blocks, cp.flow_open_block, cp.flow_block_periods);
    before_ = cp.last_cells;
    builds_before_ = cp.neighbor_builds;
    first_ = cp.period + 1;
    report(cp.period);
  }

  int first_period() const { return first_; }
  int last_period() const { return total_; }

  // Period n: the system steps to the sample t_n = 3T/4 + nT, whose cells
  // close the interval from t_{n-1} (added to the flow when `measured`),
  // then the snapshot, the progress and the checkpoint due at n. false when
  // the run stops here.
  bool period(int n, bool measured) {
    const double t_n = 0.75 * d_.T + n * d_.T;  // bottom at y = 0, moving up
    advance_to(s_, prm_.integrator, d_.dt_max, prm_.alpha, t_n, [this] { return stop_step(); });
    if (s_.t < t_n) {  // stopped within the period
      if (ends_at(n, true)) return false;
      finishing_ = true;
      advance_to(s_, prm_.integrator, d_.dt_max, prm_.alpha, t_n);
    }
    check_stable(s_);
    CellSample now = cells(s_, d_.columns);
    const bool snapshot_due = prm_.snapshot_every > 0 && n % prm_.snapshot_every == 0;
    std::optional<Sample> sample;
    if (measured || (snapshot_due && control_.on_snapshot)) sample = sample_of(s_);
    if (measured) {
      flow_.add_interval(before_, now);
      psi6_samples_.push_back(sample->order.psi6);
    }
    before_ = std::move(now);
    if (snapshot_due) {
      if (control_.on_snapshot) control_.on_snapshot(snapshot(s_, std::move(*sample), res_.snapshots, n, t_n));
      ++res_.snapshots;
    }
    report(n);
    const int every = prm_.checkpoint_every;
    const bool at_checkpoint = every > 0 && n % every == 0 && n < total_;
    if (at_checkpoint) {
      canonicalize(s_);
      if (control_.on_checkpoint)
        control_.on_checkpoint(
            checkpoint_of(s_, res_, n, flow_, before_, builds_before_ + s_.neighbors.builds(), psi6_samples_));
    }
    return !(stopped(control_.cancel) && ((at_checkpoint && control_.on_checkpoint) || ends_at(n, false)));
  }

  // docs/model.md, measurement: J(X,Y), J(Y), J and R of the measured intervals,
  // with their error bars.
  void measure() {
    res_.flow = flow_.field();
    res_.row_flow = row_flow(res_.flow);
    res_.J = total_flow(res_.flow);
    res_.R = convection_radius(res_.row_flow, res_.Ybar);
    res_.stats = flow_statistics(res_.flow, flow_.blocks(), flow_.block_periods(), res_.Ybar);
    const Blocking psi6 = blocking(psi6_samples_);
    res_.psi6_mean = psi6.mean;
    if (psi6.valid) res_.psi6_stderr = psi6.sigma;
  }

  RunResult finish(RunStatus status) {
    res_.status = status;
    res_.steps = s_.steps;
    res_.speed_limited_steps = s_.speed_limited_steps;
    res_.neighbor_builds = builds_before_ + s_.neighbors.builds();
    res_.sim_time = s_.t;
    res_.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    return std::move(res_);
  }

 private:
  void report(int n) {
    if (control_.on_progress) control_.on_progress({double(n) / total_, n, total_, s_.steps});
  }

  // Whether a stop seen in period n (while it steps towards sample n when
  // `within`, else after that sample) ends the run, or lets it run on to its
  // next checkpoint.
  bool ends_at(int n, bool within) const {
    const int every = prm_.checkpoint_every;
    if (every == 0 || !control_.finish_to_checkpoint) return true;
    const int next = within ? n + (every - n % every) % every : n + every - n % every;
    return next >= total_ || !control_.finish_to_checkpoint(next - n + (within ? 1 : 0));
  }

  const Params& prm_;
  const RunControl& control_;
  const std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
  const Derived d_;
  const int total_;
  RunResult res_;
  Watch watch_;
  // Once a stop has been seen and the run goes on to its next checkpoint
  // (finish_to_checkpoint), its steps no longer stop it.
  bool finishing_ = false;
  bool stop_step() { return !finishing_ && watch_(); }
  System s_;
  FlowAccumulator flow_;
  CellSample before_;                 // the cells at the last sample
  std::vector<double> psi6_samples_;  // the mean |psi_6,i| at each measured sample
  int first_ = 0;                     // the first period to run
  std::int64_t builds_before_ = 0;    // neighbour builds before the checkpoint resumed from
};

}  // namespace

// docs/model.md's sequence: the start and the static state (or a checkpoint of
// them), the transient's samples n = 0 .. periods_transient, then the
// measured intervals up to n = periods_transient + periods_measure.
RunResult run(const Params& prm, const RunControl& control) {
  if (auto errors = validate(prm); !errors.empty())
    throw std::invalid_argument("invalid parameter " + errors.front().field + ": " + errors.front().message);
  Runner r(prm, control);
  if (control.resume) r.resume(*control.resume);
  else if (!r.settle()) return r.finish(RunStatus::cancelled);
  int n = r.first_period();
  for (; n <= prm.periods_transient; ++n)
    if (!r.period(n, false)) return r.finish(RunStatus::cancelled);
  for (; n <= r.last_period(); ++n)
    if (!r.period(n, true)) return r.finish(RunStatus::cancelled);
  r.measure();
  return r.finish(RunStatus::completed);
}

int snapshot_count(const Params& prm) {
  const int total = prm.periods_transient + prm.periods_measure;
  return 1 + (prm.snapshot_every > 0 ? total / prm.snapshot_every + 1 : 0);
}

}  // namespace grainflow::sim
