#pragma once
// The JSON form of parameters and results, shared by the CLI and the HTTP API.

#include "sim/params.hpp"
#include "sim/run.hpp"

#include <nlohmann/json.hpp>

#include <vector>

namespace grainflow::api {

struct ParsedParams {
  sim::Params params;
  std::vector<sim::FieldError> errors;  // unknown fields, wrong types, out-of-range values
};

// A JSON object of parameters named as in sim::param_table(); absent ones
// keep their defaults. Every problem is reported, none thrown.
ParsedParams params_from_json(const nlohmann::json& body);

// Every parameter that is set, by name.
nlohmann::json params_to_json(const sim::Params&);

// The JSON Schema type of a parameter: "number", "integer" or "string".
const char* schema_type(sim::ParamType);

// One row of sim::param_table() as GET /v1/params serves it: name, type,
// default (null where it follows from other parameters), default_text, help,
// and the allowed values in JobParams' keywords: minimum or exclusiveMinimum
// and maximum or exclusiveMaximum for a number, enum for text.
nlohmann::json param_to_json(const sim::ParamInfo&);

nlohmann::json derived_to_json(const sim::Derived&);

// J, R, Ybar, surface_height, the order psi_6 (psi6_settled,
// psi6_global_settled, psi6_mean, psi6_stderr), derived quantities, settling and counts, and
// the error bars and noise-corrected values of sim::FlowStatistics (null
// where the run had too few blocks for them).
nlohmann::json result_to_json(const sim::RunResult&);

// The per-cell standard errors of J(X,Y) and the corrected J(Y), when known.
struct FlowErrors {
  std::vector<double> jx_stderr, jy_stderr;  // row-major as the field
  std::vector<double> row_flow_corrected;
};

// The flow field: cell size, grid size, per cell X, Y, jx, jy, and J(Y);
// with errors, per cell jx_stderr, jy_stderr and significant
// (sim::significant), and row_flow_corrected.
nlohmann::json flow_to_json(const sim::FlowField&, const std::vector<double>& row_flow, double cell_size,
                            const FlowErrors* errors = nullptr);

// The particles by id (x, y, vx, vy, radius), and the order psi_6 of the
// state: psi6, psi6_global and |psi_6,i| by id (psi6_local).
nlohmann::json snapshot_to_json(const sim::Snapshot&);

nlohmann::json field_errors_to_json(const std::vector<sim::FieldError>&);

}  // namespace grainflow::api
