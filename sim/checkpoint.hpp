#pragma once
// A run's state at a checkpoint (sim::Params::checkpoint_every): enough to
// go on exactly as the run would have. The random generator is used only
// for the start, so it needs no state here. encode/decode give a portable
// byte form (little-endian, versioned) for storage. Version 2 added the
// flow's block sums, version 3 the radii (Particles::radius) and the
// psi_6 of the samples so far; a checkpoint of an older version does not
// decode, so its run starts again from the beginning.

#include "sim/flow.hpp"
#include "sim/particles.hpp"

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

namespace grainflow::sim {

struct Checkpoint {
  int period = 0;  // the last sample taken, n of t_n
  double t = 0;
  std::int64_t steps = 0, speed_limited_steps = 0, neighbor_builds = 0;
  // Settling and the static surface, measured once at the start.
  double settling_time = 0, settling_energy = 0;
  bool settling_converged = false;
  std::int64_t settling_steps = 0;
  double surface_height = 0;
  int Ybar = 0;
  int snapshots = 0;  // taken so far
  // The particles by id (by_id), with the accelerations of the last step,
  // which velocity Verlet carries into the next.
  Particles particles;
  FlowField flow_sum;
  int flow_intervals = 0;
  // FlowAccumulator's block sums, for the error bars.
  std::vector<FlowField> flow_blocks;
  FlowField flow_open_block;
  int flow_block_periods = 1;
  CellSample last_cells;  // the cells at t_period, by id
  // The mean |psi_6| (sim/order.hpp) of the bed at the settled state and at
  // each measured sample so far, for RunResult's psi6 fields.
  double psi6_settled = 0, psi6_global_settled = 0;
  std::vector<double> psi6_samples;

  friend bool operator==(const Checkpoint&, const Checkpoint&) = default;
};

std::vector<std::byte> encode(const Checkpoint&);
// nullopt when the bytes are not a checkpoint of this version.
std::optional<Checkpoint> decode(std::span<const std::byte>);

}  // namespace grainflow::sim
