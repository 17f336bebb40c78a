#pragma once
// One run of the model (docs/model.md): the start on a lattice, settling with the
// vessel at rest, the static surface, the transient, the stroboscopic
// samples at t_n = 3T/4 + nT, and the flow measurement.

#include "sim/checkpoint.hpp"
#include "sim/flow.hpp"
#include "sim/params.hpp"
#include "sim/statistics.hpp"
#include "sim/system.hpp"

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <optional>
#include <vector>

namespace grainflow::sim {

// The particles at one moment, by particle id.
struct Snapshot {
  int index;        // 0 is the settled state, then one every snapshot_every periods
  int period;       // the sample n of t_n = 3T/4 + nT; -1 for the settled state
  double time;      // vibration time t; 0 for the settled state
  double bottom_y;  // y_b at that time
  std::vector<double> x, y, vx, vy;
  // d_i / 2, the same at every snapshot of a run. sim::run fills it for
  // every particle; a snapshot made elsewhere may leave it empty, which
  // means d/2 for every disk.
  std::vector<double> radius;
  // The bond-orientational order of this state (sim/order.hpp): the mean
  // of |psi_6,i| over the particles, |mean psi_6,i|, and |psi_6,i| by id,
  // for pictures coloured by it.
  double psi6 = 0, psi6_global = 0;
  std::vector<double> psi6_local;
};

struct Progress {
  double fraction;         // of the vibrated periods
  int periods_done;        // samples taken after the first: n of t_n
  int periods_total;       // periods_transient + periods_measure
  std::int64_t steps = 0;  // integration steps so far, settling included
};

// How a caller follows and stops a run. Callbacks run on the run's thread.
struct RunControl {
  std::function<void(const Progress&)> on_progress = nullptr;  // after settling and after every sample
  std::function<void(const Snapshot&)> on_snapshot = nullptr;
  // Looked at every ~65,536 particle-steps (well under a millisecond of
  // running), also within a period: a period of a tiny time step may take
  // hours, and the run must stop anyway.
  const std::atomic<bool>* cancel = nullptr;
  // Called at least every tick_interval of wall-clock time while the run
  // steps (at the same checks): a caller that learns of a stop elsewhere, in
  // the store, sets cancel here.
  std::function<void()> on_tick = nullptr;
  // Every checkpoint_every periods (Params), after that period's sample.
  std::function<void(const Checkpoint&)> on_checkpoint = nullptr;
  // Asked when cancel is set between checkpoints: true runs on to the next
  // checkpoint first (a graceful stop that would rather save its periods).
  std::function<bool(int periods_to_checkpoint)> finish_to_checkpoint = nullptr;
  // Go on from this checkpoint of a run with the same parameters, without
  // settling again and without the snapshots taken before it.
  const Checkpoint* resume = nullptr;
};

inline constexpr std::chrono::milliseconds tick_interval{100};

enum class RunStatus { completed, cancelled };

struct Settling {
  double time = 0;         // how long it took
  double energy = 0;       // kinetic energy per particle at its end
  bool converged = false;  // energy fell below settle_energy before settle_time_max
  std::int64_t steps = 0;
};

struct RunResult {
  RunStatus status = RunStatus::completed;
  Derived derived{};
  Settling settling;
  double surface_height = 0;  // h_s
  int Ybar = 0;
  FlowField flow;                // J(X,Y)
  std::vector<double> row_flow;  // J(Y)
  double J = 0, R = 0;
  FlowStatistics stats;  // error bars and the noise-corrected J, J(Y), R
  // psi_6 (sim/order.hpp): the mean |psi_6,i| and |mean psi_6,i| of the
  // settled bed, and the mean |psi_6,i| averaged over the measured samples
  // t_n (the ends of the periods_measure intervals) with its standard error
  // by blocking (sim/statistics.hpp; none with fewer than min_blocks samples).
  double psi6_settled = 0, psi6_global_settled = 0;
  double psi6_mean = 0;
  std::optional<double> psi6_stderr;
  std::int64_t steps = 0;                // all steps, settling included
  std::int64_t speed_limited_steps = 0;  // steps where alpha / max|v| < dt_max
  std::int64_t neighbor_builds = 0;
  double sim_time = 0;  // vibration time simulated
  int snapshots = 0;
  double wall_seconds = 0;  // not part of the deterministic result
};

// The disks' diameters d_i by id (Params::size_distribution), drawn from
// the sizes' random stream of the seed: the same for the same parameters
// and seed, whatever the other parameters.
std::vector<double> diameters(const Params&);

// The particles of those diameters on a loose square lattice above the
// bottom (at rest at y = b), or deposited at random from above
// (Params::initial_state), with random velocities from the seed [choice].
System initial_system(const Params&, const Derived&);

// Lets the bed come to rest with the vessel at rest [choice]. Leaves the
// system's clock at 0 with the vessel switched to vibrating, which is
// continuous in position and velocity at t = 0.
// `stop` is asked after every step; true ends the settling there.
Settling settle(System&, const Params&, const Derived&, const std::function<bool()>& stop = nullptr);

// How many snapshots a run with these parameters takes: the settled state,
// then one at every sample n = 0..periods_transient+periods_measure with
// n % snapshot_every == 0.
int snapshot_count(const Params&);

// Throws std::invalid_argument for invalid parameters or a checkpoint that
// does not fit them, and std::runtime_error when the integration becomes
// unstable.
RunResult run(const Params&, const RunControl& = {});

}  // namespace grainflow::sim
