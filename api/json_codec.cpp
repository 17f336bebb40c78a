#include "api/json_codec.hpp"

#include <cmath>
#include <limits>

namespace grainflow::api {

using nlohmann::json;

namespace {

json statistics_to_json(const sim::FlowStatistics& s) {
  const auto known = [&](double v) { return s.valid ? json(v) : json(nullptr); };
  return {{"valid", s.valid},
          {"block_periods", s.block_periods},
          {"blocks", s.blocks},
          {"J_plateau", s.J_plateau},
          {"R_plateau", s.R_plateau},
          {"noise", known(s.noise)},
          {"noise_blocks", s.noise_blocks},
          {"noise_block_periods", s.noise_block_periods}};
}

}  // namespace

ParsedParams params_from_json(const json& body) {
  ParsedParams out;
  if (!body.is_object()) {
    out.errors.push_back({"", "the body must be a JSON object of run parameters"});
    return out;
  }
  for (const auto& [name, value] : body.items()) {
    const sim::ParamInfo* info = sim::find_param(name);
    if (!info) {
      out.errors.push_back({name, "unknown parameter"});
      continue;
    }
    sim::ParamValue v;
    if (value.is_number_unsigned()) {
      const auto u = value.get<std::uint64_t>();
      if (u > std::uint64_t(std::numeric_limits<std::int64_t>::max())) {
        out.errors.push_back({name, "is too large"});
        continue;
      }
      v = std::int64_t(u);
    } else if (value.is_number_integer()) {
      v = value.get<std::int64_t>();
    } else if (value.is_number_float()) {
      const double d = value.get<double>();
      // 10.0 is an integer to a JSON reader, though it arrives as a float.
      if (info->type == sim::ParamType::integer && d == std::floor(d) && std::abs(d) < 9e15) v = std::int64_t(d);
      else v = d;
    } else if (value.is_string()) {
      v = value.get<std::string>();
    } else {
      const char* expected = info->type == sim::ParamType::text      ? "a string"
                             : info->type == sim::ParamType::integer ? "an integer"
                                                                     : "a number";
      out.errors.push_back({name, std::string("must be ") + expected + ", got " + value.type_name()});
      continue;
    }
    if (auto err = sim::assign(out.params, name, v)) out.errors.push_back(*err);
  }
  sim::merge_errors(out.errors, sim::validate(out.params));
  return out;
}

json params_to_json(const sim::Params& p) {
  json j = json::object();
  for (const sim::ParamInfo& info : sim::param_table()) {
    auto v = sim::value_of(p, info.name);
    if (!v) continue;
    std::visit([&](const auto& x) { j[std::string(info.name)] = x; }, *v);
  }
  return j;
}

const char* schema_type(sim::ParamType type) {
  return type == sim::ParamType::text ? "string" : type == sim::ParamType::integer ? "integer" : "number";
}

json param_to_json(const sim::ParamInfo& info) {
  json p = {{"name", info.name},
            {"type", schema_type(info.type)},
            {"default", nullptr},
            {"default_text", info.default_text},
            {"help", info.help}};
  if (info.default_value) std::visit([&](const auto& x) { p["default"] = x; }, *info.default_value);
  if (info.type == sim::ParamType::text) {
    p["enum"] = info.choices;
    return p;
  }
  const auto bound = [&](double v) { return info.type == sim::ParamType::integer ? json(std::int64_t(v)) : json(v); };
  p[info.range.lo_open ? "exclusiveMinimum" : "minimum"] = bound(info.range.lo);
  p[info.range.hi_open ? "exclusiveMaximum" : "maximum"] = bound(info.range.hi);
  return p;
}

json derived_to_json(const sim::Derived& d) {
  return {{"k", d.k},
          {"eta", d.eta},
          {"omega", d.omega},
          {"e", d.e},
          {"t_col", d.t_col},
          {"eta_side", d.eta_side},
          {"eta_bottom", d.eta_bottom},
          {"b", d.b},
          {"Gamma", d.Gamma},
          {"omega0", d.omega0},
          {"T", d.T},
          {"dt_max", d.dt_max},
          {"columns", d.columns}};
}

json result_to_json(const sim::RunResult& r) {
  const sim::FlowStatistics& s = r.stats;
  const auto known = [&](double v) { return s.valid ? json(v) : json(nullptr); };
  return {{"J", r.J},
          {"J_stderr", known(s.J_stderr)},
          {"J_corrected", known(s.J_corrected)},
          {"J_corrected_stderr", known(s.J_corrected_stderr)},
          {"J2_corrected", known(s.J2_corrected)},
          {"J2_corrected_stderr", known(s.J2_corrected_stderr)},
          {"R", r.R},
          {"R_stderr", known(s.R_stderr)},
          {"R_corrected", known(s.R_corrected)},
          {"statistics", statistics_to_json(s)},
          {"Ybar", r.Ybar},
          {"surface_height", r.surface_height},
          {"psi6_settled", r.psi6_settled},
          {"psi6_global_settled", r.psi6_global_settled},
          {"psi6_mean", r.psi6_mean},
          {"psi6_stderr", r.psi6_stderr ? json(*r.psi6_stderr) : json(nullptr)},
          {"derived", derived_to_json(r.derived)},
          {"settling",
           {{"time", r.settling.time},
            {"energy", r.settling.energy},
            {"converged", r.settling.converged},
            {"steps", r.settling.steps}}},
          {"steps", r.steps},
          {"speed_limited_steps", r.speed_limited_steps},
          {"neighbor_builds", r.neighbor_builds},
          {"sim_time", r.sim_time},
          {"snapshots", r.snapshots},
          {"wall_seconds", r.wall_seconds}};
}

json flow_to_json(const sim::FlowField& f, const std::vector<double>& row_flow, double cell_size,
                  const FlowErrors* errors) {
  const bool with_errors = errors && errors->jx_stderr.size() == f.jx.size() && errors->jy_stderr.size() == f.jy.size();
  json cells = json::array();
  for (int Y = 0; Y < f.rows; ++Y)
    for (int X = 0; X < f.columns; ++X) {
      json cell = {{"X", X}, {"Y", Y}, {"jx", f.Jx(X, Y)}, {"jy", f.Jy(X, Y)}};
      if (with_errors) {
        const std::size_t k = std::size_t(Y * f.columns + X);
        const double sx = errors->jx_stderr[k], sy = errors->jy_stderr[k];
        cell["jx_stderr"] = sx;
        cell["jy_stderr"] = sy;
        cell["significant"] = sim::significant(f.jx[k], f.jy[k], sx, sy);
      }
      cells.push_back(std::move(cell));
    }
  json out = {{"cell_size", cell_size},
              {"columns", f.columns},
              {"rows", f.rows},
              {"cells", std::move(cells)},
              {"row_flow", row_flow}};
  if (errors && errors->row_flow_corrected.size() == row_flow.size())
    out["row_flow_corrected"] = errors->row_flow_corrected;
  return out;
}

json snapshot_to_json(const sim::Snapshot& s) {
  return {{"index", s.index},
          {"period", s.period},
          {"time", s.time},
          {"bottom_y", s.bottom_y},
          {"particles", s.x.size()},
          {"x", s.x},
          {"y", s.y},
          {"vx", s.vx},
          {"vy", s.vy},
          {"radius", s.radius},
          {"psi6", s.psi6},
          {"psi6_global", s.psi6_global},
          {"psi6_local", s.psi6_local}};
}

json field_errors_to_json(const std::vector<sim::FieldError>& errors) {
  json a = json::array();
  for (const auto& e : errors) a.push_back({{"field", e.field}, {"message", e.message}});
  return a;
}

}  // namespace grainflow::api
