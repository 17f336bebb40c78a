// grainflow: the command-line entry point.
//   grainflow run [--name value ...]   one run, printed as one JSON object,
//                                      with --out DIR also written as files
//   grainflow serve [--port 8080 ...]   the HTTP service
//   grainflow worker --db URI ...       workers only, for more machines

#include "api/formats.hpp"
#include "api/json_codec.hpp"
#include "cli/progress.hpp"
#include "cli/serve.hpp"
#include "sim/params.hpp"
#include "sim/run.hpp"

#include <unistd.h>

#include <charconv>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace {

using namespace grainflow;

constexpr int usage_error = 2;

std::string option_name(std::string_view param) {
  std::string s(param);
  for (char& c : s)
    if (c == '_') c = '-';
  return "--" + s;
}

void print_main_help() {
  std::cout << "grainflow: DEM simulation of elastically induced convection in a vibrated granular bed\n"
               "(Taguchi, PRL 68, 1367, 1992)\n\n"
               "Usage:\n"
               "  grainflow run [options]   run one simulation and print its result as JSON\n"
               "  grainflow serve [options] serve the job API over HTTP ('grainflow serve --help')\n"
               "  grainflow worker [options] run jobs of a shared database ('grainflow worker --help')\n"
               "  grainflow --help          this text; 'grainflow run --help' lists the run options\n";
}

void print_run_help() {
  std::cout << "Usage: grainflow run [options]\n\n"
               "Runs one simulation and prints one JSON object: the parameters as used, the derived\n"
               "quantities, J, R, Ybar, surface_height, the flow field (flow), steps, sim_time, wall_seconds,\n"
               "and the error bars and noise-corrected values (J_stderr, J_corrected, J2_corrected,\n"
               "R_stderr, R_corrected, per-cell jx_stderr, jy_stderr; docs/statistics.md), and the\n"
               "bond-orientational order psi_6 of the settled bed and of the measured samples (psi6_settled,\n"
               "psi6_global_settled, psi6_mean, psi6_stderr; docs/model.md).\n"
               "Units: particle mass 1, gravity 1 (unless --gravity), lengths as the diameter.\n\n"
               "Options (default in brackets):\n";
  for (const sim::ParamInfo& p : sim::param_table()) {
    std::string left = "  " + option_name(p.name) + (p.type == sim::ParamType::text ? " NAME" : " X");
    if (left.size() < 30) left.resize(30, ' ');
    std::cout << left << p.help << " [" << p.default_text << "]\n";
  }
  std::cout << "  --snapshots                   also print the snapshots (positions and velocities)\n"
               "  --out DIR                     also write result.json, flow.csv, flow.vtk, trajectory.dump\n"
               "                                and snapshot-N.vtk into DIR (created if missing)\n"
               "  --quiet                       no progress on stderr (a bar on a terminal, else a line per 10%)\n"
               "  --help                        this text\n";
}

std::optional<sim::ParamValue> parse_value(const sim::ParamInfo& info, const std::string& text) {
  if (info.type == sim::ParamType::text) return sim::ParamValue{text};
  if (info.type == sim::ParamType::integer) {
    std::int64_t v;
    auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
    if (ec != std::errc() || end != text.data() + text.size()) return std::nullopt;
    return sim::ParamValue{v};
  }
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size()) return std::nullopt;
  return sim::ParamValue{v};
}

int fail(const std::string& message) {
  std::cerr << "grainflow: " << message << " (see 'grainflow run --help')\n";
  return usage_error;
}

void write_file(const std::filesystem::path& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  f << text;
  if (!f.flush()) throw std::runtime_error("cannot write " + path.string());
}

// The files of --out, written as the run goes: a VTK file per snapshot and
// the trajectory frame by frame, the rest at the end.
class OutputFiles {
 public:
  OutputFiles(std::filesystem::path dir, const sim::Params& params) : dir_(std::move(dir)), params_(params) {
    std::filesystem::create_directories(dir_);
    trajectory_.open(dir_ / "trajectory.dump", std::ios::binary);
    if (!trajectory_) throw std::runtime_error("cannot write " + (dir_ / "trajectory.dump").string());
  }

  void snapshot(const sim::Snapshot& s) {
    std::string text;
    api::find_writer("vtk")->particles(text, {params_, s});
    write_file(dir_ / ("snapshot-" + std::to_string(s.index) + ".vtk"), text);
    text.clear();
    api::find_writer("dump")->particles(text, {params_, s});
    if (!trajectory_.write(text.data(), std::streamsize(text.size())))
      throw std::runtime_error("cannot write " + (dir_ / "trajectory.dump").string());
  }

  void finish(const std::string& result_json, const sim::FlowField& flow) {
    write_file(dir_ / "result.json", result_json);
    for (const char* suffix : {"csv", "vtk"}) {
      std::string text;
      api::find_writer(suffix)->flow(text, {params_, flow});
      write_file(dir_ / ("flow." + std::string(suffix)), text);
    }
    if (!trajectory_.flush()) throw std::runtime_error("cannot write " + (dir_ / "trajectory.dump").string());
  }

 private:
  std::filesystem::path dir_;
  sim::Params params_;
  std::ofstream trajectory_;
};

int run_command(const std::vector<std::string>& args) {
  sim::Params params;
  bool with_snapshots = false, quiet = false;
  std::optional<std::string> out_dir;
  std::vector<sim::FieldError> errors;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--help" || a == "-h") {
      print_run_help();
      return 0;
    }
    if (a == "--snapshots") {
      with_snapshots = true;
      continue;
    }
    if (a == "--quiet") {
      quiet = true;
      continue;
    }
    if (a == "--out" || a.starts_with("--out=")) {
      if (a != "--out") out_dir = a.substr(6);
      else if (i + 1 < args.size()) out_dir = args[++i];
      else return fail("option '--out' needs a directory");
      if (out_dir->empty()) return fail("option '--out' needs a directory");
      continue;
    }
    if (a.rfind("--", 0) != 0) return fail("unexpected argument '" + a + "'");
    std::string name = a.substr(2), value;
    if (auto eq = name.find('='); eq != std::string::npos) {
      value = name.substr(eq + 1);
      name.resize(eq);
    } else if (i + 1 < args.size()) {
      value = args[++i];
    } else {
      return fail("option '" + a + "' needs a value");
    }
    for (char& c : name)
      if (c == '-') c = '_';
    const sim::ParamInfo* info = sim::find_param(name);
    if (!info) return fail("unknown option '" + a + "'");
    auto v = parse_value(*info, value);
    if (!v)
      return fail("option " + option_name(name) + ": '" + value + "' is not " +
                  (info->type == sim::ParamType::integer ? "an integer" : "a number"));
    if (auto err = sim::assign(params, name, *v)) errors.push_back(*err);
  }
  sim::merge_errors(errors, sim::validate(params));
  if (!errors.empty()) {
    std::string line;
    for (const auto& e : errors) line += (line.empty() ? "" : "; ") + option_name(e.field) + " " + e.message;
    return fail(line);
  }

  const sim::Params used = sim::with_defaults(params);
  std::optional<OutputFiles> files;
  if (out_dir) files.emplace(*out_dir, used);
  std::optional<cli::ProgressReport> progress;
  if (!quiet) progress.emplace(stderr, isatty(STDERR_FILENO) == 1, used.particles, used.periods_transient);

  nlohmann::json snapshots = nlohmann::json::array();
  sim::RunControl control;
  control.on_snapshot = [&](const sim::Snapshot& s) {
    if (with_snapshots) snapshots.push_back(api::snapshot_to_json(s));
    if (files) files->snapshot(s);
  };
  if (progress) control.on_progress = [&](const sim::Progress& p) { progress->update(p); };
  const sim::RunResult r = sim::run(params, control);
  progress.reset();
  nlohmann::json out = api::result_to_json(r);
  out["params"] = api::params_to_json(used);
  const api::FlowErrors flow_errors{r.stats.jx_stderr, r.stats.jy_stderr, r.stats.row_flow_corrected};
  out["flow"] = api::flow_to_json(r.flow, r.row_flow, params.diameter, r.stats.valid ? &flow_errors : nullptr);
  out["field"] = out["flow"];  // the old name, kept for this release (README)
  if (with_snapshots) out["snapshots"] = std::move(snapshots);
  const std::string text = out.dump(2) + "\n";
  if (files) files->finish(text, r.flow);
  std::cout << text;
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty()) {
    print_main_help();
    return usage_error;
  }
  if (args[0] == "--help" || args[0] == "-h" || args[0] == "help") {
    print_main_help();
    return 0;
  }
  if (args[0] == "run") {
    try {
      return run_command({args.begin() + 1, args.end()});
    } catch (const std::exception& e) {
      std::cerr << "grainflow: the run failed: " << e.what() << "\n";
      return 1;
    }
  }
  if (args[0] == "serve") return cli::serve_command({args.begin() + 1, args.end()});
  if (args[0] == "worker") return cli::worker_command({args.begin() + 1, args.end()});
  return fail("unknown command '" + args[0] + "'");
}
