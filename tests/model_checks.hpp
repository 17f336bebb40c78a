#pragma once
// docs/model.md's checks as plain functions (no doctest), shared by the tests and
// by bench/doc_figures.cpp, which prints the figures docs/model.md quotes
// from them.

#include "sim/integrator.hpp"
#include "sim/params.hpp"
#include "sim/run.hpp"
#include "sim/system.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <stdexcept>
#include <vector>

namespace grainflow::test {

// Particles in free space: no gravity and no walls (docs/model.md's checks).
inline sim::System free_space(sim::Particles p, const sim::Derived& d, double gravity = 0) {
  return sim::System(std::move(p), sim::ContactLaw{d.k, d.eta, 2.0}, sim::Vessel{1e9, 0, 0, false},
                     sim::WallLaw{d.k, 1.0, 0, 0}, gravity, /*has_walls=*/false);
}

struct Collision {
  double restitution, duration;
};

// docs/model.md's accelerations of every slot of s, from a plain loop: every
// pair touching within its contact distance (d, or r_i + r_j for sized
// disks), every wall within d/2 (or r_i), the sum divided by m_i, and
// gravity: the reference of the optimised loops.
inline void reference_accelerations(const sim::System& s, Eigen::ArrayXd& ax, Eigen::ArrayXd& ay) {
  const sim::Particles& p = s.p;
  const double k = s.contact.k, eta = s.contact.eta;
  ax.setZero(p.size());
  ay.setZero(p.size());
  for (int i = 0; i < p.size(); ++i)
    for (int j = 0; j < p.size(); ++j) {
      const double rx = p.x[i] - p.x[j], ry = p.y[i] - p.y[j], r = std::hypot(rx, ry);
      const double d = s.contact.sized ? p.radius[i] + p.radius[j] : s.contact.d;
      if (j == i || r >= d) continue;
      ax[i] += -k * (r - d) * rx / r - eta * (p.vx()[i] - p.vx()[j]);
      ay[i] += -k * (r - d) * ry / r - eta * (p.vy()[i] - p.vy()[j]);
    }
  if (s.has_walls) {
    const auto [yb, vw] = s.vessel.bottom(s.t);
    for (int i = 0; i < p.size(); ++i) {
      const double R = s.walls.sized ? p.radius[i] : s.walls.radius;
      // distance to the wall, inward normal, damping
      const struct {
        double gap, nx, ny, eta;
      } walls[] = {{p.x[i], 1, 0, s.walls.eta_side},
                   {s.vessel.W - p.x[i], -1, 0, s.walls.eta_side},
                   {p.y[i] - yb, 0, 1, s.walls.eta_bottom}};
      for (const auto& w : walls)
        if (w.gap < R) {
          ax[i] += s.walls.k * (R - w.gap) * w.nx - w.eta * p.vx()[i];
          ay[i] += s.walls.k * (R - w.gap) * w.ny - w.eta * (p.vy()[i] - vw);
        }
    }
  }
  const Eigen::ArrayXd m = s.masses();
  ax /= m;
  ay = ay / m - s.gravity;
}

// Two particles head-on at relative speed 1, no gravity, no walls. They
// approach from a gap of 0.5 + 0.3 dt_max, so that the contact begins 0.3 of
// a step after a step at every dt. (From a gap of exactly 0.5 it begins on a
// step, where rounding of r - d decides whether the dashpot's jump to
// -eta v is felt a step early: an O(dt) error whose sign changes from one dt
// to the next.) Contact start and end are interpolated linearly between
// steps, so that the duration is resolved better than one step.
inline Collision head_on(sim::Integrator integrator, const sim::Params& prm) {
  const sim::Derived d = sim::derive(prm);
  sim::Particles p(2);
  p.x << 10, 12.5 + 0.3 * d.dt_max;
  p.y << 10, 10;
  p.vx() << 0.5, -0.5;
  sim::System s = free_space(std::move(p), d);
  const double v_before = 1.0;
  auto gap = [&] { return std::hypot(s.p.x[1] - s.p.x[0], s.p.y[1] - s.p.y[0]) - prm.diameter; };
  double t_in = -1, t_out = -1, g_prev = gap(), t_prev = 0;
  while (s.t < 5 && t_out < 0) {
    sim::step(s, integrator, sim::adaptive_dt(s, d.dt_max, prm.alpha));
    const double g = gap();
    if (t_in < 0 && g < 0) t_in = t_prev + (s.t - t_prev) * g_prev / (g_prev - g);
    if (t_in >= 0 && g >= 0) t_out = t_prev + (s.t - t_prev) * g_prev / (g_prev - g);
    g_prev = g;
    t_prev = s.t;
  }
  if (t_out < 0) throw std::runtime_error("head_on: the contact did not end within 5 time units");
  // The particles are apart but may still be sorted in either slot order.
  const double v_after = std::abs(s.p.vx()[1] - s.p.vx()[0]);
  return {v_after / v_before, t_out - t_in};
}

// The largest relative deviation of the total energy over `steps` verlet
// steps, looked at every 500.
inline double energy_drift(sim::System& s, const sim::Params& prm, int steps) {
  const sim::Derived d = sim::derive(prm);
  const double e0 = s.kinetic_energy() + s.potential_energy();
  double worst = 0;
  for (int n = 1; n <= steps; ++n) {
    sim::step(s, sim::Integrator::verlet, sim::adaptive_dt(s, d.dt_max, prm.alpha));
    if (n % 500 == 0) worst = std::max(worst, std::abs(s.kinetic_energy() + s.potential_energy() - e0) / e0);
  }
  return worst;
}

// docs/model.md's energy check on a 6 x 6 lattice (spacing 2.2, gaps of 0.2) with
// random velocities: elastic particles (e = 1, eta = 0) collide many times
// before they fly apart.
inline double elastic_lattice_drift(int steps) {
  sim::Params prm;
  prm.restitution = 1.0;
  const sim::Derived d = sim::derive(prm);
  sim::Particles p(36);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 36; ++i) {
    p.x[i] = 2.2 * (i % 6);
    p.y[i] = 2.2 * (i / 6);
    p.vx()[i] = u(rng);
    p.vy()[i] = u(rng);
  }
  sim::System s = free_space(std::move(p), d);
  return energy_drift(s, prm, steps);
}

// The largest overlap of two disks, or of a disk with a wall or the bottom,
// in units of d.
inline double largest_overlap(const sim::System& s, double d) {
  const double r = d / 2, yb = s.vessel.bottom_y(s.t), W = s.vessel.W;
  double worst = 0;
  for (int i = 0; i < s.p.size(); ++i) {
    worst = std::max({worst, r - s.p.x[i], r - (W - s.p.x[i]), r - (s.p.y[i] - yb)});
    for (int j = i + 1; j < s.p.size(); ++j)
      worst = std::max(worst, d - std::hypot(s.p.x[i] - s.p.x[j], s.p.y[i] - s.p.y[j]));
  }
  return worst / d;
}

// A run of one particle that falls from rest, with no settling, far above
// the bottom until its first sample at t = 3T/4 (snapshot 1): with
// lattice_spacing 20 it starts at y0 = b + d/2 + 18 and is still in the air.
inline sim::Params free_fall_run(sim::Integrator integrator) {
  sim::Params prm;
  prm.particles = 1;
  prm.lattice_spacing = 20;
  prm.initial_speed = 0;
  prm.settle_time_max = 0;
  prm.periods_transient = 0;
  prm.periods_measure = 1;
  prm.snapshot_every = 1;
  prm.integrator = integrator;
  return prm;
}

// The snapshots a run takes.
inline std::vector<sim::Snapshot> snapshots_of(const sim::Params& prm) {
  std::vector<sim::Snapshot> out;
  sim::run(prm, {nullptr, [&](const sim::Snapshot& s) { out.push_back(s); }, nullptr});
  return out;
}

inline double mean(const std::vector<double>& v) {
  double m = 0;
  for (double x : v) m += x / double(v.size());
  return m;
}

// Sum of J_y over the three central columns and over the two wall columns:
// the roll directions of the paper's Fig. 3.
struct Rolls {
  double centre, walls;
};
inline Rolls rolls(const sim::FlowField& f) {
  Rolls out{0, 0};
  const int c = f.columns;
  for (int Y = 0; Y < f.rows; ++Y) {
    for (int X = c / 2 - 1; X <= c / 2 + 1; ++X) out.centre += f.Jy(X, Y);
    out.walls += f.Jy(0, Y) + f.Jy(c - 1, Y);
  }
  return out;
}

}  // namespace grainflow::test
