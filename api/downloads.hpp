#pragma once
// A job's and a sweep's results as files (api/formats.hpp): snapshots and
// the trajectory, the flow field, the sweep table and the job list. Free of
// HTTP like JobService: the server's route table maps paths onto these.

#include "api/jobs.hpp"
#include "api/formats.hpp"

#include <optional>
#include <string>
#include <string_view>

namespace grainflow::api {

class Downloads {
 public:
  Downloads(store::JobStore&, JobService&);

  // Snapshot n of a job in the format of `suffix` (dump, vtk, csv).
  Reply snapshot(const std::string& id, const std::string& index, std::string_view suffix);
  // Every snapshot of the job as one LAMMPS dump, frame after frame in
  // index order, produced a frame at a time (the server joins them: see
  // send() in server/http_server.cpp).
  Reply trajectory(const std::string& id);
  // The flow field of a finished job (csv, vtk).
  Reply flow(const std::string& id, std::string_view suffix);
  // A row per child job (point and seed) and a row per point with the mean
  // and sample std over its seeds of J, R and psi6_settled; a column for
  // every parameter that varies.
  Reply sweep_table(const std::string& id);
  // The jobs (those in `state` when given), newest first, with their
  // parameters and, once succeeded, J, R, Ybar, the surface height,
  // psi6_settled and psi6_mean.
  Reply jobs_table(const std::optional<std::string>& state);

 private:
  store::JobStore& store_;
  JobService& jobs_;
};

// Whether an Accept header asks for CSV: text/csv listed with q > 0 and
// application/json (or a wildcard) not given a higher q.
bool accepts_csv(std::string_view accept);

// A snapshot in the store's form, particles x 5 (x, y, vx, vy, radius; a
// snapshot without radii gets d/2), and back as the writers take it, with
// psi_6 recomputed from x, y, radius (sim::bond_order: it is not stored).
// A row stored before the sizes has 4 columns: its radius is d/2 of the
// job's params. Throws std::runtime_error on any other shape.
store::Snapshot to_store(const sim::Snapshot&, const sim::Params&);
sim::Snapshot to_sim(const store::Snapshot&, const sim::Params&);

}  // namespace grainflow::api
