// Checkpoints: a run resumed from one gives the results of the run that was
// never interrupted, bit for bit. And the one list of the particles' arrays
// (for_each_array) that checkpoints, snapshots and the slot sort carry.

#include "sim/checkpoint.hpp"
#include "sim/neighbor_list.hpp"
#include "sim/run.hpp"
#include "support.hpp"

#include <doctest/doctest.h>

#include <bit>
#include <cstring>
#include <numeric>
#include <string_view>
#include <type_traits>

using namespace grainflow::sim;

namespace {

Params short_run(int threads = 1) {
  Params p;
  p.gamma = 2.0;  // convecting: a wrong resume shows in the flow
  p.periods_transient = 5;
  p.periods_measure = 20;
  p.snapshot_every = 3;
  p.checkpoint_every = 5;
  p.threads = threads;
  return p;
}

using grainflow::test::same_bits;

struct Recorded {
  RunResult result;
  std::vector<Snapshot> snapshots;
  std::vector<Checkpoint> checkpoints;
};

Recorded record(const Params& prm, const Checkpoint* resume = nullptr) {
  Recorded r;
  RunControl control;
  control.on_snapshot = [&](const Snapshot& s) { r.snapshots.push_back(s); };
  control.on_checkpoint = [&](const Checkpoint& c) { r.checkpoints.push_back(c); };
  control.resume = resume;
  r.result = run(prm, control);
  return r;
}

void check_resume_is_identical(const Params& prm) {
  const Recorded whole = record(prm);
  REQUIRE(whole.checkpoints.size() ==
          std::size_t((prm.periods_transient + prm.periods_measure - 1) / prm.checkpoint_every + 1));
  for (const Checkpoint& cp : whole.checkpoints) {
    CAPTURE(cp.period);
    const Recorded resumed = record(prm, &cp);
    CHECK(same_bits(resumed.result.J, whole.result.J));
    CHECK(same_bits(resumed.result.R, whole.result.R));
    CHECK(same_bits(resumed.result.flow.jx, whole.result.flow.jx));
    CHECK(same_bits(resumed.result.flow.jy, whole.result.flow.jy));
    CHECK(same_bits(resumed.result.stats.J_stderr, whole.result.stats.J_stderr));
    CHECK(same_bits(resumed.result.stats.J2_corrected, whole.result.stats.J2_corrected));
    CHECK(same_bits(resumed.result.stats.jx_stderr, whole.result.stats.jx_stderr));
    CHECK(resumed.result.steps == whole.result.steps);
    CHECK(resumed.result.neighbor_builds == whole.result.neighbor_builds);
    CHECK(same_bits(resumed.result.sim_time, whole.result.sim_time));
    CHECK(resumed.result.surface_height == whole.result.surface_height);
    CHECK(same_bits(resumed.result.psi6_settled, whole.result.psi6_settled));
    CHECK(same_bits(resumed.result.psi6_mean, whole.result.psi6_mean));
    CHECK(resumed.result.psi6_stderr == whole.result.psi6_stderr);
    // The resumed run takes the snapshots after its checkpoint, the same ones.
    REQUIRE(resumed.snapshots.size() == whole.snapshots.size() - std::size_t(cp.snapshots));
    for (std::size_t k = 0; k < resumed.snapshots.size(); ++k) {
      const Snapshot& a = resumed.snapshots[k];
      const Snapshot& b = whole.snapshots[k + std::size_t(cp.snapshots)];
      CHECK(a.index == b.index);
      CHECK(same_bits(a.x, b.x));
      CHECK(same_bits(a.y, b.y));
      CHECK(same_bits(a.vx, b.vx));
      CHECK(same_bits(a.vy, b.vy));
      CHECK(same_bits(a.radius, b.radius));
      CHECK(same_bits(a.psi6_local, b.psi6_local));
    }
  }
}

// Particles whose every array holds a value of its own for every particle:
// 1000 k + i in the k-th array for particle i, with slot s holding particle
// ids[s]. An array added to for_each_array gets values of its own here too.
Particles distinct(const std::vector<std::int32_t>& ids) {
  Particles p(int(ids.size()));
  p.id = ids;
  int k = 0;
  for_each_array(
      [&](const char* name, auto&& a) {
        ++k;
        if (std::string_view(name) == "id") return;
        using Index = decltype(a.size());
        using Value = std::decay_t<decltype(a[0])>;
        for (std::size_t s = 0; s < ids.size(); ++s) a[Index(s)] = Value(1000 * k + ids[s]);
      },
      p);
  return p;
}

std::vector<std::int32_t> in_id_order(int n) {
  std::vector<std::int32_t> ids(static_cast<std::size_t>(n));
  std::iota(ids.begin(), ids.end(), 0);
  return ids;
}

const std::vector<std::int32_t> shuffled = {3, 0, 4, 1, 2};

}  // namespace

TEST_CASE("by_id puts every array of a particle in the slot of its id") {
  CHECK(by_id(distinct(shuffled)) == distinct(in_id_order(5)));
}

TEST_CASE("sorting the slots by id carries every array with its particle") {
  Particles p = distinct(shuffled);
  NeighborList(1.0, 0.3).sort_by_id(p);
  CHECK(p == distinct(in_id_order(5)));
}

TEST_CASE("every array of the particles survives a checkpoint's encode and decode") {
  Checkpoint c;
  c.particles = distinct(in_id_order(5));
  c.last_cells.resize(5);
  const std::optional<Checkpoint> back = decode(encode(c));
  REQUIRE(back);
  CHECK(back->particles == c.particles);
}

TEST_CASE(
    "a checkpoint stores x, y, vx, vy, ax, ay and radius as arrays of their own, as before v and a were interleaved") {
  // The format (FLOWCKP3) is that of checkpoints already in the stores: 13
  // 8-byte header values, then each array as its length and its values.
  Checkpoint c;
  c.particles = distinct(in_id_order(5));
  c.last_cells.resize(5);
  const std::vector<std::byte> bytes = encode(c);
  const Particles& p = c.particles;
  const std::vector<Eigen::ArrayXd> arrays = {p.x, p.y, p.vx(), p.vy(), p.ax(), p.ay(), p.radius};
  std::size_t at = 13 * 8;
  for (const Eigen::ArrayXd& a : arrays) {
    std::uint64_t n = 0;
    std::memcpy(&n, bytes.data() + at, sizeof n);
    REQUIRE(n == 5);
    Eigen::ArrayXd stored(5);
    std::memcpy(stored.data(), bytes.data() + at + 8, 5 * sizeof(double));
    CHECK(same_bits(stored, a));
    at += 8 + 5 * sizeof(double);
  }
}

TEST_CASE("a snapshot holds the particles by id, as the checkpoint of the same sample does") {
  // Snapshots every 3 periods and checkpoints every 5 meet at samples 0 and
  // 15; the snapshot is taken from the slots in cell order, the checkpoint
  // after they are put in id order.
  const Recorded r = record(short_run());
  int compared = 0;
  for (const Checkpoint& c : r.checkpoints)
    for (const Snapshot& s : r.snapshots)
      if (s.period == c.period) {
        CAPTURE(c.period);
        const auto vec = [](const auto& a) { return std::vector<double>(a.begin(), a.end()); };
        CHECK(same_bits(s.x, vec(c.particles.x)));
        CHECK(same_bits(s.y, vec(c.particles.y)));
        CHECK(same_bits(s.vx, vec(c.particles.vx())));
        CHECK(same_bits(s.vy, vec(c.particles.vy())));
        ++compared;
      }
  CHECK(compared == 2);
}

TEST_CASE("a checkpoint survives encode and decode unchanged") {
  const Recorded r = record(short_run());
  REQUIRE(!r.checkpoints.empty());
  const Checkpoint& cp = r.checkpoints.back();
  const std::vector<std::byte> bytes = encode(cp);
  const std::optional<Checkpoint> back = decode(bytes);
  REQUIRE(back);
  CHECK(*back == cp);
}

TEST_CASE("bytes that are not a whole checkpoint decode to nothing") {
  const std::vector<std::byte> bytes = encode(record(short_run()).checkpoints.front());
  CHECK_FALSE(decode(std::span(bytes).first(bytes.size() - 1)));
  CHECK_FALSE(decode(std::span(bytes).first(8)));
  CHECK_FALSE(decode({}));
  std::vector<std::byte> wrong = bytes;
  wrong[0] ^= std::byte{1};  // the magic number
  CHECK_FALSE(decode(wrong));
  std::vector<std::byte> longer = bytes;
  longer.push_back(std::byte{0});
  CHECK_FALSE(decode(longer));
}

TEST_CASE("a run resumed from any of its checkpoints gives bit-identical J, R, flow and snapshots") {
  check_resume_is_identical(short_run());  // from periods 0, 5, 10, 15, 20 of 0..25
}

TEST_CASE("resuming is bit-identical with two threads too") {
  // Two threads meet at every step, slow for 100 particles on a busy
  // machine: a shorter run, checkpoints at periods 0 and 5 of 0..10.
  Params prm = short_run(2);
  prm.periods_transient = 2;
  prm.periods_measure = 8;
  check_resume_is_identical(prm);
}

TEST_CASE("resuming is bit-identical with disks of their own sizes and masses, from a random start") {
  Params prm = short_run();
  prm.size_distribution = SizeDistribution::bidisperse;
  prm.mass = MassRule::area;
  prm.initial_state = InitialState::random;
  prm.periods_measure = 15;
  check_resume_is_identical(prm);  // from periods 0, 5, 10, 15 of 0..20
}

TEST_CASE("a checkpoint of a run with other sizes is refused") {
  Params prm = short_run();
  prm.periods_measure = 1;
  prm.snapshot_every = 0;
  const Recorded r = record(prm);
  REQUIRE_FALSE(r.checkpoints.empty());
  prm.size_distribution = SizeDistribution::uniform;
  prm.size_dispersity = 0.1;
  RunControl control;
  control.resume = &r.checkpoints.front();
  CHECK_THROWS_AS(run(prm, control), std::invalid_argument);
}

TEST_CASE("a cancel between checkpoints may run on to the next one and save it") {
  const Params prm = short_run();
  std::atomic<bool> cancel{false};
  std::vector<Checkpoint> saved;
  int asked = -1;
  RunControl control;
  control.on_progress = [&](const Progress& p) {
    if (p.periods_done == 7) cancel = true;
  };
  control.cancel = &cancel;
  control.on_checkpoint = [&](const Checkpoint& c) { saved.push_back(c); };
  control.finish_to_checkpoint = [&](int periods) {
    if (asked < 0) asked = periods;  // asked again at 8 and 9
    return true;
  };
  const RunResult r = run(prm, control);
  CHECK(r.status == RunStatus::cancelled);
  CHECK(asked == 3);           // from period 7 to 10
  REQUIRE(saved.size() == 3);  // 0, 5 and 10
  CHECK(saved.back().period == 10);
}

TEST_CASE("a checkpoint of a run with other parameters is refused") {
  const Recorded r = record(short_run());
  Params other = short_run();
  other.particles = 50;
  CHECK_THROWS_AS(run(other, RunControl{.resume = &r.checkpoints.front()}), std::invalid_argument);
}
