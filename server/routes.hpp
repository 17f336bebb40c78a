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

// Whether a server started with a token asks for it on the route. Open are
// the health check and the page's files, which hold no data and which a
// browser loads before it can send a token.
enum class Access { token, open };

struct Route {
  Route(std::string method, std::string path, Handler handler, Access access = Access::token);

  std::string method;
  std::string path;  // "/v1/jobs/{id}/snapshots/{n}.svg"
  Handler handler;
  Access access;
  std::string regex;    // path_regex(path)
  std::regex compiled;  // for the 405 check of unmatched requests
};

// In matching order: cpp-httplib serves a request with the first route of
// its method whose regex matches the whole path.
const std::vector<Route>& route_table();

// Whether a request path is one of an open route's (any method).
bool open_path(const std::string& path);

// "{id}" becomes a job or sweep id, any other "{name}" one path segment of
// up to 32 characters (without dots unless a literal suffix such as ".svg"
// follows, so "3.svg" is never taken as an index); "." is literal.
std::string path_regex(std::string_view path);

}  // namespace grainflow::server
