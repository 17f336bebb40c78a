#include "sim/checkpoint.hpp"

#include <bit>
#include <cstring>
#include <numeric>
#include <type_traits>

namespace grainflow::sim {

namespace {

static_assert(std::endian::native == std::endian::little, "the checkpoint format is little-endian");

constexpr std::uint64_t magic = 0x33'50'4b'43'57'4f'4c'46;  // "FLOWCKP3"

// The particles' arrays that a checkpoint stores, in for_each_array's order:
// the doubles, v and a component by component (x, y, vx, vy, ax, ay,
// radius, as before they were interleaved in memory). The ids are not
// stored, as the particles are by id.
template <class A>
constexpr bool stored =
    std::is_same_v<std::decay_t<A>, Eigen::ArrayXd> || std::is_same_v<std::decay_t<A>, Particles::Component> ||
    std::is_same_v<std::decay_t<A>, Particles::ConstComponent>;
template <class A>
constexpr bool implied = std::is_same_v<std::decay_t<A>, decltype(Particles::id)>;

class Writer {
 public:
  void u64(std::uint64_t v) { raw(&v, sizeof v); }
  void i64(std::int64_t v) { raw(&v, sizeof v); }
  void f64(double v) { raw(&v, sizeof v); }
  template <class V>  // std::vector<double> or Eigen::ArrayXd
  void doubles(const V& v) {
    u64(std::uint64_t(v.size()));
    raw(v.data(), std::size_t(v.size()) * sizeof(double));
  }
  void doubles(const Particles::ConstComponent& v) {
    u64(std::uint64_t(v.size()));
    for (Eigen::Index k = 0; k < v.size(); ++k) f64(v[k]);
  }
  void field(const FlowField& f) {
    i64(f.columns);
    i64(f.rows);
    doubles(f.jx);
    doubles(f.jy);
  }
  std::vector<std::byte> out;

 private:
  void raw(const void* p, std::size_t n) {
    if (n == 0) return;  // p may be the null data() of an empty vector
    const auto* b = static_cast<const std::byte*>(p);
    out.insert(out.end(), b, b + n);
  }
};

class Reader {
 public:
  explicit Reader(std::span<const std::byte> in) : in_(in) {}
  bool u64(std::uint64_t& v) { return raw(&v, sizeof v); }
  bool i64(std::int64_t& v) { return raw(&v, sizeof v); }
  bool f64(double& v) { return raw(&v, sizeof v); }
  bool i32(int& v) {
    std::int64_t w = 0;
    if (!i64(w) || w < INT32_MIN || w > INT32_MAX) return false;
    v = int(w);
    return true;
  }
  template <class V>  // std::vector<double> or Eigen::ArrayXd
  bool doubles(V& v, std::uint64_t max) {
    std::uint64_t n = 0;
    if (!u64(n) || n > max || n > (in_.size() - pos_) / sizeof(double)) return false;
    v.resize(decltype(v.size())(n));
    return raw(v.data(), n * sizeof(double));
  }
  // A field whose arrays hold columns x rows values.
  bool field(FlowField& f, std::uint64_t max) {
    return i32(f.columns) && i32(f.rows) && doubles(f.jx, max) && doubles(f.jy, max) && f.columns >= 0 && f.rows >= 0 &&
           f.jx.size() == std::size_t(f.columns) * std::size_t(f.rows) && f.jy.size() == f.jx.size();
  }
  bool done() const { return pos_ == in_.size(); }

 private:
  bool raw(void* p, std::size_t n) {
    if (in_.size() - pos_ < n) return false;
    if (n == 0) return true;  // p may be the null data() of an empty vector
    std::memcpy(p, in_.data() + pos_, n);
    pos_ += n;
    return true;
  }
  std::span<const std::byte> in_;
  std::size_t pos_ = 0;
};

}  // namespace

std::vector<std::byte> encode(const Checkpoint& c) {
  Writer w;
  w.u64(magic);
  w.i64(c.period);
  w.f64(c.t);
  w.i64(c.steps);
  w.i64(c.speed_limited_steps);
  w.i64(c.neighbor_builds);
  w.f64(c.settling_time);
  w.f64(c.settling_energy);
  w.i64(c.settling_converged);
  w.i64(c.settling_steps);
  w.f64(c.surface_height);
  w.i64(c.Ybar);
  w.i64(c.snapshots);
  for_each_array(
      [&](const char*, const auto& a) {
        static_assert(stored<decltype(a)> || implied<decltype(a)>, "a new kind of array needs a new format version");
        if constexpr (stored<decltype(a)>) w.doubles(a);
      },
      c.particles);
  w.field(c.flow_sum);
  w.i64(c.flow_intervals);
  w.u64(c.flow_blocks.size());
  for (const FlowField& b : c.flow_blocks) w.field(b);
  w.field(c.flow_open_block);
  w.i64(c.flow_block_periods);
  w.u64(c.last_cells.size());
  for (const Cell& cell : c.last_cells) {
    w.i64(cell.X);
    w.i64(cell.Y);
  }
  w.f64(c.psi6_settled);
  w.f64(c.psi6_global_settled);
  w.doubles(c.psi6_samples);
  return std::move(w.out);
}

std::optional<Checkpoint> decode(std::span<const std::byte> bytes) {
  Reader r(bytes);
  Checkpoint c;
  std::uint64_t m = 0, cells = 0;
  std::int64_t converged = 0;
  constexpr std::uint64_t max_values = std::uint64_t(1) << 32;
  bool ok = r.u64(m) && m == magic && r.i32(c.period) && r.f64(c.t) && r.i64(c.steps) && r.i64(c.speed_limited_steps) &&
            r.i64(c.neighbor_builds) && r.f64(c.settling_time) && r.f64(c.settling_energy) && r.i64(converged) &&
            r.i64(c.settling_steps) && r.f64(c.surface_height) && r.i32(c.Ybar) && r.i32(c.snapshots);
  // Read as separate arrays, then put in place once their length, the
  // particle count, is known (the components need v and a sized).
  std::vector<Eigen::ArrayXd> arrays;
  for_each_array(
      [&](const char*, const auto& a) {
        if constexpr (stored<decltype(a)>) ok = ok && r.doubles(arrays.emplace_back(), max_values);
      },
      c.particles);
  if (!ok) return std::nullopt;
  const std::size_t n = std::size_t(arrays.front().size());
  if (n > std::size_t(INT32_MAX / 2)) return std::nullopt;  // v and a hold 2 n values
  for (const Eigen::ArrayXd& a : arrays)
    if (std::size_t(a.size()) != n) return std::nullopt;
  c.particles = Particles(int(n));
  Particles& p = c.particles;
  std::size_t next = 0;
  for_each_array(
      [&](const char*, auto&& a) {
        if constexpr (stored<decltype(a)>) a = arrays[next++];
      },
      p);
  std::uint64_t blocks = 0;
  ok = ok && r.field(c.flow_sum, max_values) && r.i32(c.flow_intervals) && r.u64(blocks) &&
       blocks <= std::uint64_t(max_flow_blocks);
  if (!ok) return std::nullopt;
  c.flow_blocks.resize(blocks);
  for (FlowField& b : c.flow_blocks) ok = ok && r.field(b, max_values) && b.columns == c.flow_sum.columns;
  ok = ok && r.field(c.flow_open_block, max_values) && c.flow_open_block.columns == c.flow_sum.columns &&
       r.i32(c.flow_block_periods) && c.flow_block_periods >= 1 && r.u64(cells) && cells == n;
  if (!ok) return std::nullopt;
  c.settling_converged = converged != 0;
  c.last_cells.resize(cells);
  for (Cell& cell : c.last_cells)
    if (!r.i32(cell.X) || !r.i32(cell.Y)) return std::nullopt;
  if (!r.f64(c.psi6_settled) || !r.f64(c.psi6_global_settled) || !r.doubles(c.psi6_samples, max_values))
    return std::nullopt;
  if (!r.done()) return std::nullopt;
  return c;
}

}  // namespace grainflow::sim
