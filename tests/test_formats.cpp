// The file writers on hand-made frames, content negotiation, and the route
// table's path patterns. The real readers (LAMMPS, VTK, pandas, ASE) read the
// served files in tests/formats_readers.py.

#include "api/downloads.hpp"
#include "api/formats.hpp"
#include "server/routes.hpp"

#include <doctest/doctest.h>

#include <regex>
#include <set>

using namespace grainflow;

namespace {

sim::Params two_disks() {
  sim::Params p;
  p.particles = 2;
  p.width = 10;
  p.diameter = 2;
  return p;
}

// Two particles with the bottom at y_b = 0.5: the vessel frame subtracts it.
// Without radii they are d/2 = 1; |psi_6,i| as sim::run gives it.
const sim::Snapshot frame{3, 4, 12.5, 0.5, {1.0, 0.1}, {1.5, 3.25}, {0.25, -1.0}, {2.0, 1e-300}, {}, 0, 0, {0.5, 0.25}};

std::string write(std::string_view suffix) {
  std::string out;
  api::find_writer(suffix)->particles(out, {two_disks(), frame});
  return out;
}

}  // namespace

TEST_CASE("a LAMMPS dump frame has dump custom's header, ids from 1 and y above the bottom") {
  // x reaches 0.1 - r = -0.9 past the left wall; y: the bottom 0 (and the
  // first disk's edge 1 - r = 0) to the top of the second, 2.75 + r.
  CHECK(write("dump") ==
        "ITEM: TIMESTEP\n3\n"
        "ITEM: NUMBER OF ATOMS\n2\n"
        "ITEM: BOX BOUNDS ff ff pp\n-0.90000000000000002 10\n0 3.75\n-1 1\n"
        "ITEM: ATOMS id type x y z vx vy vz radius psi6\n"
        "1 1 1 1 0 0.25 2 0 1 0.5\n"
        "2 1 0.10000000000000001 2.75 0 -1 1e-300 0 1 0.25\n");
}

TEST_CASE("a VTK snapshot is POLYDATA with a vertex per particle, radius, psi6 and velocity") {
  const std::string vtk = write("vtk");
  CHECK(vtk.starts_with("# vtk DataFile Version 3.0\ngrainflow snapshot 3, period 4, t = 12.5, "));
  CHECK(vtk.find("\nASCII\nDATASET POLYDATA\nPOINTS 2 double\n1 1 0\n0.10000000000000001 2.75 0\n"
                 "VERTICES 2 4\n1 0\n1 1\n"
                 "POINT_DATA 2\nSCALARS radius double 1\nLOOKUP_TABLE default\n1\n1\n"
                 "FIELD FieldData 1\npsi6 1 2 double\n0.5\n0.25\n"
                 "VECTORS velocity double\n0.25 2 0\n-1 1e-300 0\n") != std::string::npos);
}

TEST_CASE("a snapshot CSV holds the lab-frame numbers with 17 significant digits") {
  CHECK(write("csv") ==
        "id,x,y,vx,vy,radius,psi6\n1,1,1.5,0.25,2,1,0.5\n2,0.10000000000000001,3.25,-1,1e-300,1,0.25\n");
}

TEST_CASE("each writer gives every disk its own radius and |psi_6,i|, and the dump box reaches each edge") {
  // Three disks in a row, radii 0.5, 0.75, 1.25: the middle one has both
  // others as neighbours (gaps 1.5 < 1.3 x 1.25 and 2.5 < 1.3 x 2), at 180
  // degrees, so exp(6 i theta) = 1 for both bonds; the outer ones see only
  // the middle one. psi6_local given (as sim::run gives it) is written as it is.
  sim::Snapshot s{
      0, -1, 0, 0, {2, 3.5, 6}, {1, 1, 1}, {0, 0, 0}, {0, 0, 0}, {0.5, 0.75, 1.25}, 0.6, 0.6, {0.25, 0.5, 1}};
  const sim::Params p = two_disks();
  std::string dump, vtk, csv;
  api::find_writer("dump")->particles(dump, {p, s});
  api::find_writer("vtk")->particles(vtk, {p, s});
  api::find_writer("csv")->particles(csv, {p, s});
  // y: the largest disk's edges 1 -+ 1.25 (the others' lie inside); z: +-1.25, the largest radius.
  CHECK(dump.find("ITEM: BOX BOUNDS ff ff pp\n0 10\n-0.25 2.25\n-1.25 1.25\n") != std::string::npos);
  CHECK(dump.find("1 1 2 1 0 0 0 0 0.5 0.25\n2 1 3.5 1 0 0 0 0 0.75 0.5\n3 1 6 1 0 0 0 0 1.25 1\n") !=
        std::string::npos);
  CHECK(vtk.find("SCALARS radius double 1\nLOOKUP_TABLE default\n0.5\n0.75\n1.25\n"
                 "FIELD FieldData 1\npsi6 1 3 double\n0.25\n0.5\n1\n") != std::string::npos);
  CHECK(csv == "id,x,y,vx,vy,radius,psi6\n1,2,1,0,0,0.5,0.25\n2,3.5,1,0,0,0.75,0.5\n3,6,1,0,0,1.25,1\n");

  // Without psi6_local the writers compute it from x, y, radius: 1 for all three here.
  s.psi6_local.clear();
  const sim::Snapshot filled = api::with_sizes_and_order(s, p);
  CHECK(filled.psi6_local == std::vector<double>{1, 1, 1});
  CHECK(filled.psi6 == 1);
}

TEST_CASE("a stored snapshot keeps each radius; a 4-column row of a store written before sizes reads as d/2") {
  const sim::Params p = two_disks();  // d = 2
  sim::Snapshot s{2, 5, 1.5, 0, {2, 3.5}, {1, 1}, {0.5, 0}, {0, -0.5}, {0.5, 0.75}, 0, 0, {}};
  const store::Snapshot stored = api::to_store(s, p);
  CHECK(stored.state.shape == std::vector<std::int64_t>{2, 5});
  CHECK(stored.state.data == std::vector<double>{2, 1, 0.5, 0, 0.5, 3.5, 1, 0, -0.5, 0.75});
  const sim::Snapshot back = api::to_sim(stored, p);
  CHECK(back.x == s.x);
  CHECK(back.vy == s.vy);
  CHECK(back.radius == s.radius);
  // 1.5 apart, below 1.3 (0.5 + 0.75): one neighbour each, recomputed on the way back.
  CHECK(back.psi6_local == std::vector<double>{1, 1});

  const store::Snapshot old{{0, -1, 0, 0, 2, "settled"}, {{2, 4}, {2, 1, 0.5, 0, 3.5, 1, 0, -0.5}}};
  const sim::Snapshot read = api::to_sim(old, p);
  CHECK(read.radius == std::vector<double>{1, 1});
  CHECK(read.vy == s.vy);
  const store::Snapshot odd{{0, -1, 0, 0, 2, "settled"}, {{2, 3}, {2, 1, 0.5, 3.5, 1, 0}}};
  CHECK_THROWS_AS(api::to_sim(odd, p), std::runtime_error);
}

TEST_CASE("the flow writers go X fastest, CSV a column per flow array, VTK at the cell centres") {
  sim::FlowField f;
  f.columns = 2;
  f.rows = 2;
  f.jx = {0.5, -0.5, 0, 1.0 / 3};
  f.jy = {0, 0.25, -1, 2};
  const sim::Params p = two_disks();
  std::string csv, vtk;
  api::find_writer("csv")->flow(csv, {p, f});
  api::find_writer("vtk")->flow(vtk, {p, f});
  CHECK(csv == "X,Y,jx,jy\n0,0,0.5,0\n1,0,-0.5,0.25\n0,1,0,-1\n1,1,0.33333333333333331,2\n");
  CHECK(vtk.find("\nDATASET STRUCTURED_POINTS\nDIMENSIONS 2 2 1\nORIGIN 1 1 0\nSPACING 2 2 2\n"
                 "POINT_DATA 4\nVECTORS J double\n0.5 0 0\n-0.5 0.25 0\n0 -1 0\n0.33333333333333331 2 0\n") !=
        std::string::npos);
  CHECK(api::flow_columns().size() == 2);
}

TEST_CASE("flow.csv carries the per-cell standard errors where the run has them") {
  sim::FlowField f;
  f.columns = 2;
  f.rows = 1;
  f.jx = {0.5, -0.25};
  f.jy = {0, 1};
  const api::FlowErrors errors{{0.125, 0.1}, {0.0625, 2}, {}};
  const sim::Params p = two_disks();
  std::string csv;
  api::find_writer("csv")->flow(csv, {p, f, &errors});
  CHECK(csv == "X,Y,jx,jy,jx_stderr,jy_stderr\n0,0,0.5,0,0.125,0.0625\n1,0,-0.25,1,0.10000000000000001,2\n");
}

TEST_CASE("a CSV table leaves absent cells empty and quotes text with commas or quotes") {
  api::Table t{
      {"kind", "note", "J"},
      {{std::string("run"), std::string("a,b \"c\""), 0.1}, {std::monostate{}, std::monostate{}, std::int64_t(3)}}};
  std::string out;
  api::find_writer("csv")->table(out, t);
  CHECK(out == "kind,note,J\nrun,\"a,b \"\"c\"\"\",0.10000000000000001\n,,3\n");
}

TEST_CASE("a format that cannot hold the data says so, and unknown suffixes have no writer") {
  std::string out;
  CHECK_THROWS_AS(api::find_writer("dump")->flow(out, {two_disks(), sim::FlowField{}}), std::logic_error);
  CHECK_THROWS_AS(api::find_writer("vtk")->table(out, {}), std::logic_error);
  CHECK(api::find_writer("xyz") == nullptr);
  CHECK(api::find_writer("dump")->frames_concatenate());
  CHECK_FALSE(api::find_writer("vtk")->frames_concatenate());
}

TEST_CASE("Accept: text/csv gives CSV unless application/json is preferred") {
  CHECK(api::accepts_csv("text/csv"));
  CHECK(api::accepts_csv("text/csv, */*;q=0.8"));
  CHECK(api::accepts_csv("application/json;q=0.5, TEXT/CSV"));
  CHECK(api::accepts_csv("text/csv, application/json"));
  CHECK_FALSE(api::accepts_csv(""));
  CHECK_FALSE(api::accepts_csv("*/*"));
  CHECK_FALSE(api::accepts_csv("application/json, text/csv;q=0.5"));
  CHECK_FALSE(api::accepts_csv("text/csv;q=0"));
  CHECK_FALSE(api::accepts_csv("text/html,application/xhtml+xml,application/xml;q=0.9,*/*;q=0.8"));
}

TEST_CASE("a path parameter takes dots only before a literal suffix, so 3.svg is never an index") {
  CHECK(server::path_regex("/v1/jobs/{id}/snapshots/{n}") == "/v1/jobs/([A-Za-z0-9_-]{1,64})/snapshots/([^/.]{1,32})");
  CHECK(server::path_regex("/v1/jobs/{id}/snapshots/{n}.svg") ==
        "/v1/jobs/([A-Za-z0-9_-]{1,64})/snapshots/([^/]{1,32})\\.svg");
  const std::regex bare(server::path_regex("/v1/jobs/{id}/snapshots/{n}"));
  CHECK(std::regex_match("/v1/jobs/ab-1/snapshots/3", bare));
  CHECK_FALSE(std::regex_match("/v1/jobs/ab-1/snapshots/3.svg", bare));
}

TEST_CASE("every route is declared once, and a GET path is served by the first route that matches it") {
  std::set<std::pair<std::string, std::string>> seen;
  for (const server::Route& r : server::route_table()) {
    CHECK_MESSAGE(seen.insert({r.method, r.path}).second, "declared twice: " << r.method << " " << r.path);
    CHECK(bool(r.handler));
    // httplib serves the first match: no route of the same method may shadow a later one.
    const std::string example =
        std::regex_replace(std::regex_replace(r.path, std::regex(R"(\{id\})"), "abc"), std::regex(R"(\{n\})"), "7");
    for (const server::Route& first : server::route_table()) {
      if (&first == &r) break;
      const bool shadowed = first.method == r.method && std::regex_match(example, first.compiled);
      CHECK_FALSE_MESSAGE(shadowed, r.path << " is shadowed by " << first.path);
    }
  }
}
