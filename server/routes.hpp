#pragma once
// Every HTTP route of the service, declared once in route_table(): method,
// path as in openapi.yaml (which is also the route's label in the metrics)
// and handler. The regular expression that matches a request path is
// derived from the path, so the table is the only list of routes.

#include "api/downloads.hpp"
#include "api/jobs.hpp"
#include "api/onsets.hpp"
#include "api/sweeps.hpp"
#include "server/metrics.hpp"

#include <regex>
#include <string>
#include <string_view>
#include <vector>

namespace httplib {
struct Request;
}

namespace grainflow::server {

// What a handler may reach.
struct Services {
  api::JobService& jobs;
  api::SweepService& sweeps;
  api::OnsetService& onsets;
  api::Downloads& downloads;
  store::JobStore& store;
  Metrics& metrics;
};

using Handler = api::Reply (*)(const Services&, const httplib::Request&);

struct Route {
  Route(std::string method, std::string path, Handler handler);

  std::string method;
  std::string path;      // "/v1/jobs/{id}/snapshots/{n}.svg"
  Handler handler;
  std::string regex;     // path_regex(path)
  std::regex compiled;   // for the 405 check of unmatched requests
};

// In matching order: cpp-httplib serves a request with the first route of
// its method whose regex matches the whole path.
const std::vector<Route>& route_table();

// "{id}" becomes a job or sweep id, any other "{name}" one path segment of
// up to 32 characters (without dots unless a literal suffix such as ".svg"
// follows, so "3.svg" is never taken as an index); "." is literal.
std::string path_regex(std::string_view path);

}  // namespace grainflow::server
