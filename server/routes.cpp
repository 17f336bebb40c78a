#include "server/routes.hpp"

#include "server/http_server.hpp"

#include <httplib.h>

#include <optional>

namespace grainflow::server {

namespace {

using Req = const httplib::Request&;
using S = const Services&;
using api::Reply;

constexpr const char* id_pattern = "([A-Za-z0-9_-]{1,64})";

std::optional<std::string> header(Req req, const char* name) {
  if (!req.has_header(name)) return std::nullopt;
  return req.get_header_value(name);
}

std::optional<std::string> param(Req req, const char* name) {
  if (!req.has_param(name)) return std::nullopt;
  return req.get_param_value(name);
}

bool json_content_type(Req req) {
  if (!req.has_header("Content-Type")) return true;
  std::string type = req.get_header_value("Content-Type");
  type = type.substr(0, type.find(';'));
  while (!type.empty() && type.back() == ' ') type.pop_back();
  for (char& c : type) c = char(std::tolower(static_cast<unsigned char>(c)));
  return type == "application/json" || type.ends_with("+json");
}

Reply not_json(const char* what) {
  return Reply::of(
      {415, "Unsupported media type",
       std::string("send ") + what + " as JSON with Content-Type: application/json (curl --json '{...}')"});
}

Reply text(const char* content_type, std::string body) { return {200, nullptr, {}, content_type, std::move(body)}; }

// The file of web/ at the request's path.
Reply web_file(S, Req req) {
  for (const WebFile& f : web_files())
    if (f.path == req.path) return {200, nullptr, {}, std::string(f.content_type), std::string(f.body)};
  return Reply::of({404, "Not found", "the web page has no file " + req.path});
}

// JSON, or the CSV file when the Accept header asks for it; caches learn
// that the body depends on the header.
template <typename Json, typename Csv>
Reply negotiated(Req req, Json as_json, Csv as_csv) {
  Reply r = api::accepts_csv(req.get_header_value("Accept")) ? as_csv() : as_json();
  r.headers.emplace_back("Vary", "Accept");
  return r;
}

}  // namespace

Route::Route(std::string method, std::string path, Handler handler, Access access)
    : method(std::move(method)),
      path(std::move(path)),
      handler(handler),
      access(access),
      regex(path_regex(this->path)),
      compiled(regex) {}

std::string path_regex(std::string_view path) {
  std::string out;
  for (std::size_t i = 0; i < path.size(); ++i) {
    if (path[i] == '.') {
      out += "\\.";
    } else if (path[i] == '{') {
      const std::size_t close = path.find('}', i);
      const std::string_view name = path.substr(i + 1, close - i - 1);
      const bool suffix_follows = close + 1 < path.size() && path[close + 1] == '.';
      out += name == "id" ? id_pattern : suffix_follows ? "([^/]{1,32})" : "([^/.]{1,32})";
      i = close;
    } else {
      out += path[i];
    }
  }
  return out;
}

const std::vector<Route>& route_table() {
  static const std::vector<Route> all = {
      {"GET", "/healthz",
       [](S s, Req) {
         s.store.queue_depth();  // the database answers
         return Reply::ok({{"status", "ok"}});
       },
       Access::open},
      {"GET", "/metrics", [](S s, Req) { return text("text/plain; version=0.0.4", s.metrics.render(s.store)); }},
      {"GET", "/openapi.yaml", [](S, Req) { return text("application/yaml", openapi_yaml); }},
      {"POST", "/v1/jobs",
       [](S s, Req req) {
         if (!json_content_type(req)) return not_json("the parameters");
         return s.jobs.create(req.body, header(req, "Idempotency-Key"));
       }},
      {"GET", "/v1/jobs",
       [](S s, Req req) {
         return s.jobs.list({param(req, "state"), param(req, "limit"), param(req, "page_token")});
       }},
      {"GET", "/v1/jobs/{id}", [](S s, Req req) { return s.jobs.get(req.matches[1]); }},
      {"DELETE", "/v1/jobs/{id}", [](S s, Req req) { return s.jobs.remove(req.matches[1]); }},
      {"POST", "/v1/jobs/{id}:cancel", [](S s, Req req) { return s.jobs.cancel(req.matches[1]); }},
      {"GET", "/v1/jobs/{id}/result", [](S s, Req req) { return s.jobs.result(req.matches[1]); }},
      {"GET", "/v1/jobs.csv", [](S s, Req req) { return s.downloads.jobs_table(param(req, "state")); }},
      {"GET", "/v1/jobs/{id}/flow",
       [](S s, Req req) {
         const std::string id = req.matches[1];
         return negotiated(
             req, [&] { return s.jobs.flow(id); }, [&] { return s.downloads.flow(id, "csv"); });
       }},
      {"GET", "/v1/jobs/{id}/flow.csv", [](S s, Req req) { return s.downloads.flow(req.matches[1], "csv"); }},
      {"GET", "/v1/jobs/{id}/flow.vtk", [](S s, Req req) { return s.downloads.flow(req.matches[1], "vtk"); }},
      {"GET", "/v1/jobs/{id}/trajectory.dump", [](S s, Req req) { return s.downloads.trajectory(req.matches[1]); }},
      {"GET", "/v1/jobs/{id}/snapshots", [](S s, Req req) { return s.jobs.snapshots(req.matches[1]); }},
      {"GET", "/v1/jobs/{id}/flow.svg", [](S s, Req req) { return s.jobs.flow_svg(req.matches[1]); }},
      {"GET", "/v1/jobs/{id}/snapshots/{n}.svg",
       [](S s, Req req) { return s.jobs.snapshot_svg(req.matches[1], req.matches[2], param(req, "color")); }},
      {"GET", "/v1/jobs/{id}/snapshots/{n}.dump",
       [](S s, Req req) { return s.downloads.snapshot(req.matches[1], req.matches[2], "dump"); }},
      {"GET", "/v1/jobs/{id}/snapshots/{n}.vtk",
       [](S s, Req req) { return s.downloads.snapshot(req.matches[1], req.matches[2], "vtk"); }},
      {"GET", "/v1/jobs/{id}/snapshots/{n}.csv",
       [](S s, Req req) { return s.downloads.snapshot(req.matches[1], req.matches[2], "csv"); }},
      {"GET", "/v1/jobs/{id}/snapshots/{n}",
       [](S s, Req req) {
         const std::string id = req.matches[1], n = req.matches[2];
         return negotiated(
             req, [&] { return s.jobs.snapshot(id, n); }, [&] { return s.downloads.snapshot(id, n, "csv"); });
       }},
      {"GET", "/v1/params", [](S, Req) { return api::JobService::params(); }},
      {"POST", "/v1/sweeps",
       [](S s, Req req) {
         if (!json_content_type(req)) return not_json("the sweep");
         return s.sweeps.create(req.body, header(req, "Idempotency-Key"));
       }},
      {"GET", "/v1/sweeps",
       [](S s, Req req) {
         return s.sweeps.list({std::nullopt, param(req, "limit"), param(req, "page_token")});
       }},
      {"GET", "/v1/sweeps/{id}", [](S s, Req req) { return s.sweeps.get(req.matches[1]); }},
      {"POST", "/v1/sweeps/{id}:cancel", [](S s, Req req) { return s.sweeps.cancel(req.matches[1]); }},
      {"GET", "/v1/sweeps/{id}/J.svg", [](S s, Req req) { return s.sweeps.curve_svg(req.matches[1], "J"); }},
      {"GET", "/v1/sweeps/{id}/R.svg", [](S s, Req req) { return s.sweeps.curve_svg(req.matches[1], "R"); }},
      {"GET", "/v1/sweeps/{id}/table.csv", [](S s, Req req) { return s.downloads.sweep_table(req.matches[1]); }},
      {"POST", "/v1/onsets",
       [](S s, Req req) {
         if (!json_content_type(req)) return not_json("the onset study");
         return s.onsets.create(req.body, header(req, "Idempotency-Key"));
       }},
      {"GET", "/v1/onsets",
       [](S s, Req req) {
         return s.onsets.list({std::nullopt, param(req, "limit"), param(req, "page_token")});
       }},
      {"GET", "/v1/onsets/{id}", [](S s, Req req) { return s.onsets.get(req.matches[1]); }},
      {"POST", "/v1/onsets/{id}:cancel", [](S s, Req req) { return s.onsets.cancel(req.matches[1]); }},
      // The page (web/): the entry module /app.js imports the others by
      // relative paths, so they are served at their paths under web/.
      {"GET", "/", web_file, Access::open},
      {"GET", "/app.js", web_file, Access::open},
      {"GET", "/style.css", web_file, Access::open},
      {"GET", "/{module}.js", web_file, Access::open},
      {"GET", "/views/{view}.js", web_file, Access::open},
  };
  return all;
}

bool open_path(const std::string& path) {
  for (const Route& r : route_table())
    if (r.access == Access::open && std::regex_match(path, r.compiled)) return true;
  return false;
}

}  // namespace grainflow::server
