#include "sim/run.hpp"

#include "sim/integrator.hpp"
#include "sim/statistics.hpp"
#include "sim/surface.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <ranges>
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
    const bool finite = std::isfinite(p.x[i]) && std::isfinite(p.y[i]) && std::isfinite(p.vx[i]) &&
                        std::isfinite(p.vy[i]);
    const bool inside = p.x[i] > -d && p.x[i] < s.vessel.W + d && p.y[i] > yb - d;
    if (!finite || !inside) {
      std::ostringstream m;
      m << "the integration became unstable at t = " << s.t << ": particle " << p.id[std::size_t(i)]
        << " is at (" << p.x[i] << ", " << p.y[i] << ") with velocity (" << p.vx[i] << ", " << p.vy[i]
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

// Positions and velocities: the accelerations are the integrator's, not the
// state a snapshot shows.
Snapshot snapshot(const System& s, int index, int period, double time) {
  const Particles p = by_id(s.p);
  const auto vec = [](const Eigen::ArrayXd& a) { return std::vector<double>(a.begin(), a.end()); };
  return {index, period, time, s.vessel.bottom_y(s.t), vec(p.x), vec(p.y), vec(p.vx), vec(p.vy)};
}

// Puts the slots in id order and forces a neighbour-list rebuild, so that
// what follows depends on the particles' state alone, not on the history of
// the slot order and the list: the run goes on identically whether it
// continues here or resumes from a checkpoint taken here.
void canonicalize(System& s) { s.neighbors.sort_by_id(s.p, s.pool.get()); }

Checkpoint checkpoint_of(const System& s, const RunResult& res, int period, const FlowAccumulator& flow,
                         const CellSample& last_cells, std::int64_t builds) {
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
  return c;
}

// The state of a canonical system (slots in id order) from a checkpoint.
void restore(System& s, const Checkpoint& c, const Params& prm) {
  const std::size_t n = std::size_t(prm.particles);
  const bool by_id_order = std::ranges::equal(c.particles.id, std::views::iota(std::int32_t(0), std::int32_t(n)));
  if (std::size_t(c.particles.size()) != n || !by_id_order || c.last_cells.size() != n || c.period < 0 ||
      c.period >= prm.periods_transient + prm.periods_measure || c.snapshots > snapshot_count(prm))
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

System initial_system(const Params& prm, const Derived& d) {
  const double a = prm.lattice_spacing, r = prm.diameter / 2;
  // Columns whose disks clear both walls, centred in the vessel.
  const int columns = std::max(1, int(std::floor((prm.width - prm.diameter) / a)) + 1);
  const double x0 = (prm.width - (columns - 1) * a) / 2;
  const double y0 = d.b + r + (a - prm.diameter);  // one gap a - d above the bottom at rest
  Particles p(prm.particles);
  std::mt19937_64 rng(prm.seed);
  for (int i = 0; i < prm.particles; ++i) {
    p.x[i] = x0 + (i % columns) * a;
    p.y[i] = y0 + (i / columns) * a;
    p.vx[i] = prm.initial_speed * symmetric_unit(rng);
    p.vy[i] = prm.initial_speed * symmetric_unit(rng);
  }
  System s(std::move(p), ContactLaw{d.k, d.eta, prm.diameter}, Vessel{prm.width, d.b, d.omega0, false},
           WallLaw{d.k, r, d.eta_side, d.eta_bottom}, prm.gravity);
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

RunResult run(const Params& prm, const RunControl& control) {
  if (auto errors = validate(prm); !errors.empty())
    throw std::invalid_argument("invalid parameter " + errors.front().field + ": " + errors.front().message);
  const auto start = std::chrono::steady_clock::now();
  RunResult res;
  const Derived& d = res.derived = derive(prm);
  const int total = prm.periods_transient + prm.periods_measure;
  auto report = [&](int n, std::int64_t steps) {
    if (control.on_progress) control.on_progress({double(n) / total, n, total, steps});
  };
  std::int64_t builds_before = 0;  // neighbour builds before the checkpoint resumed from
  auto finish = [&](RunStatus status, const System& s) {
    res.status = status;
    res.steps = s.steps;
    res.speed_limited_steps = s.speed_limited_steps;
    res.neighbor_builds = builds_before + s.neighbors.builds();
    res.sim_time = s.t;
    res.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return res;
  };

  Watch watch(control, prm.particles);
  // Once a stop has been seen and the run goes on to its next checkpoint
  // (finish_to_checkpoint), its steps no longer stop it.
  bool finishing = false;
  const std::function<bool()> stop_step = [&] { return !finishing && watch(); };
  System s = initial_system(prm, d);
  FlowAccumulator flow(d.columns);
  CellSample before;
  int first = 0;
  if (const Checkpoint* cp = control.resume) {
    restore(s, *cp, prm);
    res.settling = {cp->settling_time, cp->settling_energy, cp->settling_converged, cp->settling_steps};
    res.surface_height = cp->surface_height;
    res.Ybar = cp->Ybar;
    res.snapshots = cp->snapshots;
    flow.restore(cp->flow_sum, cp->flow_intervals, cp->flow_blocks, cp->flow_open_block, cp->flow_block_periods);
    before = cp->last_cells;
    builds_before = cp->neighbor_builds;
    first = cp->period + 1;
    report(cp->period, s.steps);
  } else {
    res.settling = settle(s, prm, d, stop_step);
    if (stopped(control.cancel)) return finish(RunStatus::cancelled, s);
    res.surface_height = surface_height(s.p, s.vessel.bottom_y(0), prm.diameter, d.columns);
    res.Ybar = surface_row(res.surface_height, prm.diameter);
    if (control.on_snapshot) control.on_snapshot(snapshot(s, res.snapshots, -1, 0));
    ++res.snapshots;
    report(0, s.steps);
  }

  const int every = prm.checkpoint_every;
  // Whether a stop seen in period n (while it steps towards sample n when
  // `within`, else after that sample) ends the run, or lets it run on to its
  // next checkpoint.
  const auto ends_at = [&](int n, bool within) {
    if (every == 0 || !control.finish_to_checkpoint) return true;
    const int next = within ? n + (every - n % every) % every : n + every - n % every;
    return next >= total || !control.finish_to_checkpoint(next - n + (within ? 1 : 0));
  };
  for (int n = first; n <= total; ++n) {
    const double t_n = 0.75 * d.T + n * d.T;  // bottom at y = 0, moving up
    advance_to(s, prm.integrator, d.dt_max, prm.alpha, t_n, stop_step);
    if (s.t < t_n) {  // stopped within the period
      if (ends_at(n, true)) return finish(RunStatus::cancelled, s);
      finishing = true;
      advance_to(s, prm.integrator, d.dt_max, prm.alpha, t_n);
    }
    check_stable(s);
    CellSample now = cells(s, d.columns);
    if (n > prm.periods_transient) flow.add_interval(before, now);
    before = std::move(now);
    if (prm.snapshot_every > 0 && n % prm.snapshot_every == 0) {
      if (control.on_snapshot) control.on_snapshot(snapshot(s, res.snapshots, n, t_n));
      ++res.snapshots;
    }
    report(n, s.steps);
    const bool at_checkpoint = every > 0 && n % every == 0 && n < total;
    if (at_checkpoint) {
      canonicalize(s);
      if (control.on_checkpoint)
        control.on_checkpoint(checkpoint_of(s, res, n, flow, before, builds_before + s.neighbors.builds()));
    }
    if (stopped(control.cancel) && ((at_checkpoint && control.on_checkpoint) || ends_at(n, false)))
      return finish(RunStatus::cancelled, s);
  }
  res.flow = flow.field();
  res.row_flow = row_flow(res.flow);
  res.J = total_flow(res.flow);
  res.R = convection_radius(res.row_flow, res.Ybar);
  res.stats = flow_statistics(res.flow, flow.blocks(), flow.block_periods(), res.Ybar);
  return finish(RunStatus::completed, s);
}

int snapshot_count(const Params& prm) {
  const int total = prm.periods_transient + prm.periods_measure;
  return 1 + (prm.snapshot_every > 0 ? total / prm.snapshot_every + 1 : 0);
}

}  // namespace grainflow::sim
