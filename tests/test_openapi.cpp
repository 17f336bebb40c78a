// openapi.yaml against the server: the routes it registers, the bodies it
// returns over HTTP (checked against the documented schemas) and the run
// parameters of sim::param_table().

#include "service_fixture.hpp"
#include "sim/params.hpp"

#include <doctest/doctest.h>
#include <valijson/adapters/nlohmann_json_adapter.hpp>
#include <valijson/schema.hpp>
#include <valijson/schema_parser.hpp>
#include <valijson/validation_results.hpp>
#include <valijson/validator.hpp>
#include <yaml-cpp/yaml.h>

#include <charconv>
#include <cmath>
#include <fstream>
#include <map>
#include <memory>
#include <regex>
#include <set>
#include <sstream>

using namespace grainflow;
using nlohmann::json;
using test::body_of;
using test::post_json;
using test::wait_for;

namespace {

// --- YAML to JSON ------------------------------------------------------------

// Plain scalars are typed as YAML 1.2's core schema types them; quoted and
// block scalars are strings.
json scalar_to_json(const YAML::Node& n) {
  const std::string& s = n.Scalar();
  if (n.Tag() == "!") return s;
  if (s.empty() || s == "~" || s == "null" || s == "Null" || s == "NULL") return nullptr;
  if (s == "true" || s == "True" || s == "TRUE") return true;
  if (s == "false" || s == "False" || s == "FALSE") return false;
  static const std::regex integer("[-+]?[0-9]+");
  static const std::regex real(R"([-+]?(\.[0-9]+|[0-9]+(\.[0-9]*)?)([eE][-+]?[0-9]+)?)");
  if (std::regex_match(s, integer)) {
    std::int64_t v = 0;
    const char* begin = s.data() + (s[0] == '+' ? 1 : 0);
    const auto [end, ec] = std::from_chars(begin, s.data() + s.size(), v);
    if (ec == std::errc() && end == s.data() + s.size()) return v;
  }
  if (std::regex_match(s, real)) return std::stod(s);
  return s;
}

json yaml_to_json(const YAML::Node& n) {
  switch (n.Type()) {
    case YAML::NodeType::Map: {
      json j = json::object();
      for (const auto& kv : n) j[kv.first.Scalar()] = yaml_to_json(kv.second);
      return j;
    }
    case YAML::NodeType::Sequence: {
      json j = json::array();
      for (const auto& item : n) j.push_back(yaml_to_json(item));
      return j;
    }
    case YAML::NodeType::Scalar: return scalar_to_json(n);
    default: return nullptr;
  }
}

// The document the server serves, parsed once.
const json& spec() {
  static const json doc = yaml_to_json(YAML::Load(server::openapi_yaml));
  return doc;
}

// "#/components/schemas/Job" -> that node.
const json& resolve(const json& node) {
  const json* n = &node;
  for (int depth = 0; n->is_object() && n->contains("$ref"); ++depth) {
    if (depth > 10) throw std::runtime_error("$ref loop");
    const std::string ref = (*n)["$ref"];
    if (!ref.starts_with("#/")) throw std::runtime_error("not a local $ref: " + ref);
    const json::json_pointer ptr(ref.substr(1));
    if (!spec().contains(ptr)) throw std::runtime_error("unresolved $ref: " + ref);
    n = &spec()[ptr];
  }
  return *n;
}

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}
std::string upper(std::string s) {
  for (char& c : s) c = char(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

const std::vector<std::string> http_methods = {"get", "put", "post", "delete", "patch", "head", "options", "trace"};

// --- JSON Schema validation ------------------------------------------------
//
// OpenAPI 3.1's Schema Object is JSON Schema 2020-12 with a few annotations of
// its own; valijson implements draft 7. openapi.yaml keeps to the keywords
// that mean the same in both (schema_keywords, checked by the first test
// case), so that draft 7 validates what the document says:
// - a value that may be null says so by a type list, [number, "null"], in
//   both dialects; OpenAPI 3.0's `nullable` is not a keyword of either (draft
//   7 would ignore it and refuse the nulls), so it is outside the list;
// - exclusiveMinimum/exclusiveMaximum are numbers and `const` exists, as from
//   draft 6 on;
// - a $ref stands alone but for a description: draft 7 ignores the siblings
//   of a $ref, 2020-12 applies them;
// - 2020-12's own keywords ($defs, prefixItems, dependentRequired,
//   unevaluatedProperties) and OpenAPI's (discriminator, xml, externalDocs)
//   are outside the list, as draft 7 would skip them unchecked;
// - description, default, title, example(s) are annotations; of the formats
//   valijson checks date-time (RFC 3339) and passes others, such as uri.
//   valijson 1.0 applies `format` to any value, where JSON Schema applies it
//   to strings only ([string, "null"] with format: date-time refuses null),
//   so for_valijson() puts each format under "if": {"type": "string"}.
// Integers are checked strictly: 10.0 in a body where an integer is
// documented fails (the server writes integers as integers).

const std::set<std::string> schema_keywords = {
    "$ref",      "type",      "properties", "required", "additionalProperties", "items",
    "enum",      "const",     "minimum",    "maximum",  "exclusiveMinimum",     "exclusiveMaximum",
    "minLength", "maxLength", "pattern",    "format",   "description",          "default",
    "examples",  "example",   "title"};

// The document's schemas as valijson reads them alike (see above).
json for_valijson(const json& node) {
  if (node.is_array()) {
    json out = json::array();
    for (const json& item : node) out.push_back(for_valijson(item));
    return out;
  }
  if (!node.is_object()) return node;
  json out = json::object();
  for (const auto& [key, child] : node.items()) out[key] = for_valijson(child);
  if (out.contains("format") && out["format"].is_string()) {
    out["if"] = {{"type", "string"}};
    out["then"] = {{"format", out["format"]}};
    out.erase("format");
  }
  return out;
}

// A schema of the document, parsed by valijson with the document's
// components beside it, so that its "#/components/..." references resolve
// as in the document (a draft 7 validator ignores the unknown key).
const valijson::Schema& compiled(const json& schema) {
  static std::map<std::string, std::unique_ptr<valijson::Schema>> cache;
  std::unique_ptr<valijson::Schema>& slot = cache[schema.dump()];
  if (!slot) {
    json root = for_valijson(schema);
    root["components"] = for_valijson(spec()["components"]);
    slot = std::make_unique<valijson::Schema>();
    valijson::SchemaParser(valijson::SchemaParser::kDraft7)
        .populateSchema(valijson::adapters::NlohmannJsonAdapter(root), *slot);
  }
  return *slot;
}

// Every way `value` breaks `schema`, each as "<root>.path: what".
std::vector<std::string> schema_errors(const json& schema, const json& value) {
  valijson::Validator validator(valijson::Validator::kStrongTypes);
  valijson::ValidationResults results;
  validator.validate(compiled(schema), valijson::adapters::NlohmannJsonAdapter(value), &results);
  std::vector<std::string> errors;
  for (const valijson::ValidationResults::Error& e : results) {
    std::string where;
    for (const std::string& part : e.context) where += part;
    errors.push_back(where + ": " + e.description + " (" + value.dump().substr(0, 80) + ")");
  }
  return errors;
}

const json& component(const std::string& name) { return spec()["components"]["schemas"][name]; }

// Visits every schema object reachable inside `node` without following $ref.
void each_schema(const json& node, const std::string& where,
                 const std::function<void(const json&, const std::string&)>& f) {
  f(node, where);
  if (!node.is_object()) return;
  if (node.contains("properties"))
    for (const auto& [name, s] : node["properties"].items()) each_schema(s, where + "/properties/" + name, f);
  if (node.contains("items")) each_schema(node["items"], where + "/items", f);
  if (node.contains("additionalProperties") && node["additionalProperties"].is_object())
    each_schema(node["additionalProperties"], where + "/additionalProperties", f);
}

// Every schema in the document: components, parameters, headers and media types.
std::vector<std::pair<std::string, json>> all_schemas() {
  std::vector<std::pair<std::string, json>> out;
  const std::function<void(const json&, const std::string&)> walk = [&](const json& node, const std::string& where) {
    if (node.is_object()) {
      for (const auto& [key, child] : node.items()) {
        if (key == "schema") out.emplace_back(where + "/schema", child);
        else walk(child, where + "/" + key);
      }
    } else if (node.is_array()) {
      for (std::size_t i = 0; i < node.size(); ++i) walk(node[i], where + "/" + std::to_string(i));
    }
  };
  walk(spec()["paths"], "#/paths");
  walk(spec()["components"]["parameters"], "#/components/parameters");
  walk(spec()["components"]["headers"], "#/components/headers");
  walk(spec()["components"]["responses"], "#/components/responses");
  for (const auto& [name, s] : spec()["components"]["schemas"].items())
    out.emplace_back("#/components/schemas/" + name, s);
  return out;
}

// --- responses against the document -----------------------------------------

const json& operation(const std::string& method, const std::string& path) {
  const json& paths = spec()["paths"];
  if (!paths.contains(path) || !paths[path].contains(lower(method)))
    throw std::runtime_error("openapi.yaml has no " + method + " " + path);
  return paths[path][lower(method)];
}

// Checks that the response's status is documented for the operation, that
// its content type is a documented one, that every documented header is
// there and that a JSON body matches the documented schema. Returns the body.
json expect_documented(const std::string& method, const std::string& path, const httplib::Result& r) {
  REQUIRE_MESSAGE(r, method << " " << path << ": no response: " << httplib::to_string(r.error()));
  const std::string status = std::to_string(r->status);
  INFO(method << " " << path << " -> " << status << ": " << r->body.substr(0, 300));
  const json& responses = operation(method, path)["responses"];
  REQUIRE_MESSAGE(responses.contains(status), "status " << status << " is not documented");
  const json& response = resolve(responses[status]);
  const json headers = response.value("headers", json::object());
  for (const auto& [name, _] : headers.items())
    CHECK_MESSAGE(r->has_header(name.c_str()), "documented header " << name << " is missing");
  if (!response.contains("content")) {
    CHECK_MESSAGE(r->body.empty(), "a body where none is documented");
    return nullptr;
  }
  std::string type = r->get_header_value("Content-Type");
  type = type.substr(0, type.find(';'));
  REQUIRE_MESSAGE(response["content"].contains(type), "content type " << type << " is not documented");
  const json& media = response["content"][type];
  if (!type.ends_with("json")) {
    for (const std::string& e : schema_errors(media["schema"], json(r->body))) FAIL_CHECK(e);
    return r->body;
  }
  const json body = json::parse(r->body);
  for (const std::string& e : schema_errors(media["schema"], body)) FAIL_CHECK(e);
  return body;
}

const std::string short_run = R"({"periods_transient": 2, "periods_measure": 4, "snapshot_every": 2})";
const std::string long_run = R"({"periods_transient": 10, "periods_measure": 20000, "snapshot_every": 0})";

}  // namespace

TEST_CASE("openapi.yaml is the compiled-in document, OpenAPI 3.1, its schemas in the keywords draft 7 reads alike") {
  std::ifstream file(GRAINFLOW_OPENAPI_FILE);
  REQUIRE(file);
  std::stringstream text;
  text << file.rdbuf();
  CHECK_MESSAGE(text.str() == server::openapi_yaml, "the server's copy is stale: re-run cmake");
  CHECK(text.str().find(")openapi_yaml\"") == std::string::npos);

  CHECK(spec()["openapi"] == "3.1.0");
  CHECK(spec()["info"]["title"].is_string());
  const json& bearer = spec()["components"]["securitySchemes"]["bearerAuth"];
  CHECK(bearer["type"] == "http");
  CHECK(bearer["scheme"] == "bearer");
  // The token is optional: anonymous access is one of the alternatives.
  CHECK(spec()["security"] == json::parse(R"([{}, {"bearerAuth": []}])"));

  for (const auto& [where, root] : all_schemas()) {
    each_schema(root, where, [&](const json& s, const std::string& at) {
      INFO(at);
      REQUIRE(s.is_object());
      for (const auto& [key, _] : s.items()) CHECK_MESSAGE(schema_keywords.count(key), "keyword " << key);
      if (s.contains("$ref")) {
        CHECK_NOTHROW(resolve(s));
        for (const auto& [key, _] : s.items())
          CHECK_MESSAGE((key == "$ref" || key == "description"), "keyword " << key << " beside a $ref");
      }
      if (s.contains("required"))
        for (const json& name : s["required"])
          CHECK_MESSAGE(s.value("properties", json::object()).contains(name.get<std::string>()),
                        "required " << name << " is not a property");
    });
    // valijson refuses what is no draft 7 schema: an unknown type name, a
    // minimum that is no number, a $ref to nowhere.
    INFO(where);
    CHECK_NOTHROW(compiled(root));
  }
}

TEST_CASE("every registered route is documented and every documented operation is a route") {
  std::set<std::pair<std::string, std::string>> registered, documented;
  for (const server::Route& r : server::HttpServer::routes()) registered.insert({r.method, r.path});
  for (const auto& [path, item] : spec()["paths"].items())
    for (const std::string& m : http_methods)
      if (item.contains(m)) documented.insert({upper(m), path});
  for (const auto& r : registered)
    CHECK_MESSAGE(documented.count(r), "undocumented route " << r.first << " " << r.second);
  for (const auto& d : documented)
    CHECK_MESSAGE(registered.count(d), "documented but not served: " << d.first << " " << d.second);

  for (const auto& [method, path] : registered) {
    if (!documented.count({method, path})) continue;
    INFO(method << " " << path);
    const json& item = spec()["paths"][path];
    const json& op = item[lower(method)];
    CHECK(op["operationId"].is_string());
    CHECK_MESSAGE(op.value("description", "").find("curl ") != std::string::npos, "no curl example");

    // Every {name} of the path is a declared path parameter, and only those.
    std::set<std::string> in_path, declared;
    static const std::regex brace(R"(\{([^}]+)\})");
    for (auto it = std::sregex_iterator(path.begin(), path.end(), brace); it != std::sregex_iterator(); ++it)
      in_path.insert((*it)[1]);
    for (const json* params : {&item, &op})
      for (const json& p : params->value("parameters", json::array()))
        if (resolve(p)["in"] == "path") {
          declared.insert(resolve(p)["name"].get<std::string>());
          CHECK(resolve(p)["required"] == true);
        }
    CHECK(in_path == declared);

    // Errors every route can give: the pre-routing checks and the 405 of the path.
    const json& responses = op["responses"];
    for (const char* status : {"405", "411", "413"}) CHECK_MESSAGE(responses.contains(status), status);
    static const std::set<std::string> open_paths = {"/healthz",        "/", "/app.js", "/style.css", "/{module}.js",
                                                     "/views/{view}.js"};
    if (open_paths.count(path)) {
      CHECK(op["security"] == json::array());
      CHECK_FALSE(responses.contains("401"));
    } else {
      CHECK_FALSE(op.contains("security"));  // the document's: optional bearer
      CHECK(responses.contains("401"));
    }
    // Every route that reads the store may find it failing.
    static const std::set<std::string> storeless = {"/openapi.yaml", "/v1/params",      "/", "/app.js", "/style.css",
                                                    "/{module}.js",  "/views/{view}.js"};
    CHECK(responses.contains("503") != bool(storeless.count(path)));
    if (path.starts_with("/v1/jobs/")) CHECK(responses.contains("404"));
    for (const auto& [status, response_ref] : responses.items()) {
      const json& response = resolve(response_ref);
      CHECK(response["description"].is_string());
      if (status[0] != '4' && status[0] != '5') continue;
      REQUIRE(response.contains("content"));
      CHECK(response["content"].size() == 1);
      CHECK(response["content"]["application/problem+json"]["schema"] ==
            json({{"$ref", "#/components/schemas/Problem"}}));
      if (status == "503") CHECK(response["headers"].contains("Retry-After"));
      if (status == "401") CHECK(response["headers"].contains("WWW-Authenticate"));
      if (status == "405") CHECK(response["headers"].contains("Allow"));
    }
  }
  const json& create = operation("POST", "/v1/jobs")["responses"];
  for (const char* status : {"200", "201", "400", "415", "422", "503"}) CHECK_MESSAGE(create.contains(status), status);
  CHECK(resolve(create["201"])["headers"].contains("Location"));
}

TEST_CASE("JobParams is the parameter table: every name with its type, default and allowed values") {
  const json& schema = component("JobParams");
  CHECK(schema["type"] == "object");
  CHECK(schema["additionalProperties"] == false);
  CHECK_FALSE(schema.contains("required"));
  const json& props = schema["properties"];
  CHECK(props.size() == sim::param_table().size());

  for (const sim::ParamInfo& info : sim::param_table()) {
    const std::string name(info.name);
    INFO(name);
    REQUIRE(props.contains(name));
    const json& p = props[name];
    CHECK_FALSE(p.value("description", "").empty());
    CHECK(p["type"] == api::schema_type(info.type));

    // A default that depends on other parameters is described, not stated.
    if (info.default_value) {
      REQUIRE(p.contains("default"));
      std::visit([&](const auto& v) { CHECK(p["default"] == json(v)); }, *info.default_value);
      CHECK(schema_errors(p, p["default"]).empty());
    } else {
      CHECK_FALSE(p.contains("default"));
      CHECK_MESSAGE(p["description"].get<std::string>().find("Default: " + info.default_text) != std::string::npos,
                    "the derived default '" << info.default_text << "' is not described");
    }

    if (info.type == sim::ParamType::text) {
      CHECK(p["enum"] == json(info.choices));
      for (const char* key : {"minimum", "exclusiveMinimum", "maximum", "exclusiveMaximum"})
        CHECK_FALSE(p.contains(key));
      continue;
    }
    CHECK_FALSE(p.contains("enum"));
    const sim::ParamRange& range = info.range;
    const char* lo_key = range.lo_open ? "exclusiveMinimum" : "minimum";
    const char* hi_key = range.hi_open ? "exclusiveMaximum" : "maximum";
    REQUIRE(p.contains(lo_key));
    REQUIRE(p.contains(hi_key));
    CHECK(p[lo_key].get<double>() == range.lo);
    CHECK(p[hi_key].get<double>() == range.hi);
    CHECK_FALSE(p.contains(range.lo_open ? "minimum" : "exclusiveMinimum"));
    CHECK_FALSE(p.contains(range.hi_open ? "maximum" : "exclusiveMaximum"));
  }
}

TEST_CASE("validation refuses a value just outside the documented range, naming the range") {
  for (const sim::ParamInfo& info : sim::param_table()) {
    if (info.type == sim::ParamType::text) continue;
    const std::string name(info.name);
    INFO(name);
    const json& p = component("JobParams")["properties"][name];
    const bool lo_open = p.contains("exclusiveMinimum"), hi_open = p.contains("exclusiveMaximum");
    const double lo = p[lo_open ? "exclusiveMinimum" : "minimum"], hi = p[hi_open ? "exclusiveMaximum" : "maximum"];
    // The nearest value outside: the open end itself, or one step past a
    // closed one (an integer step for integers).
    const double below = lo_open ? lo : info.type == sim::ParamType::integer ? lo - 1 : std::nextafter(lo, -INFINITY);
    const double above = hi_open ? hi : info.type == sim::ParamType::integer ? hi + 1 : std::nextafter(hi, INFINITY);
    for (const double outside : {below, above}) {
      CAPTURE(outside);
      const json value = info.type == sim::ParamType::integer ? json(std::int64_t(outside)) : json(outside);
      CHECK_FALSE(schema_errors(p, value).empty());
      const api::ParsedParams out = api::params_from_json({{name, value}});
      REQUIRE_FALSE(out.errors.empty());
      CHECK(out.errors[0].field == name);
      CHECK(out.errors[0].message.find("must be in " + info.range.text()) != std::string::npos);
    }
  }
}

TEST_CASE("the server's responses carry exactly the documented fields") {
  test::TempDir dir;
  test::Service service(dir.file("jobs.db"));
  auto c = service.client();

  expect_documented("GET", "/healthz", c.Get("/healthz"));
  const json yaml = expect_documented("GET", "/openapi.yaml", c.Get("/openapi.yaml"));
  CHECK(yaml == server::openapi_yaml);

  // A run from submission to its data.
  const json created = expect_documented("POST", "/v1/jobs", post_json(c, "/v1/jobs", short_run));
  REQUIRE(created["id"].is_string());
  const std::string id = created["id"];
  const std::string base = "/v1/jobs/" + id;
  const json done = wait_for(c, id, {"succeeded", "failed"});
  REQUIRE(done["state"] == "succeeded");
  const json job = expect_documented("GET", "/v1/jobs/{id}", c.Get(base.c_str()));
  CHECK(job["finished_at"].is_string());

  // params: as used, every default filled in; equal to the documented defaults.
  for (const sim::ParamInfo& info : sim::param_table()) {
    const std::string name(info.name);
    const bool optional_alternative = name == "stiffness" || name == "damping" || name == "omega0";
    CHECK_MESSAGE(job["params"].contains(name) != optional_alternative, name);
    const json& p = component("JobParams")["properties"][name];
    if (p.contains("default") && name != "periods_transient" && name != "periods_measure" && name != "snapshot_every")
      CHECK_MESSAGE(job["params"][name] == p["default"], name << ": " << job["params"][name] << " vs " << p["default"]);
  }

  expect_documented("GET", "/v1/jobs", c.Get("/v1/jobs"));
  const json page = expect_documented("GET", "/v1/jobs", c.Get("/v1/jobs?state=succeeded&limit=1"));
  CHECK(page["jobs"].size() == 1);
  const json result = expect_documented("GET", "/v1/jobs/{id}/result", c.Get((base + "/result").c_str()));
  CHECK(result["id"] == id);
  const json flow = expect_documented("GET", "/v1/jobs/{id}/flow", c.Get((base + "/flow").c_str()));
  CHECK(flow["cells"].size() == flow["rows"].get<std::size_t>() * flow["columns"].get<std::size_t>());
  const json list = expect_documented("GET", "/v1/jobs/{id}/snapshots", c.Get((base + "/snapshots").c_str()));
  REQUIRE(list["snapshots"].size() == 5);
  for (const json& s : list["snapshots"]) {
    const json snap =
        expect_documented("GET", "/v1/jobs/{id}/snapshots/{n}", c.Get(s["href"].get<std::string>().c_str()));
    CHECK(snap["kind"] == s["kind"]);
    CHECK(snap["x"].size() == snap["particles"].get<std::size_t>());
  }
  const auto metrics = expect_documented("GET", "/metrics", c.Get("/metrics"));
  CHECK(metrics.get<std::string>().find("grainflow_queue_depth") != std::string::npos);
  CHECK(expect_documented("GET", "/v1/jobs/{id}/flow.svg", c.Get((base + "/flow.svg").c_str()))
            .get<std::string>()
            .find("<svg") != std::string::npos);
  expect_documented("GET", "/v1/jobs/{id}/snapshots/{n}.svg", c.Get((base + "/snapshots/0.svg").c_str()));
  CHECK(expect_documented("GET", "/v1/jobs/{id}/snapshots/{n}.svg",
                          c.Get((base + "/snapshots/x.svg").c_str()))["status"] == 400);
  CHECK(expect_documented("GET", "/v1/jobs/{id}/snapshots/{n}.svg",
                          c.Get((base + "/snapshots/99.svg").c_str()))["status"] == 404);
  for (const char* path : {"/", "/app.js", "/style.css"})
    CHECK_FALSE(expect_documented("GET", path, c.Get(path)).get<std::string>().empty());
  CHECK_FALSE(expect_documented("GET", "/{module}.js", c.Get("/api.js")).get<std::string>().empty());
  CHECK_FALSE(expect_documented("GET", "/views/{view}.js", c.Get("/views/job.js")).get<std::string>().empty());
  CHECK(expect_documented("GET", "/views/{view}.js", c.Get("/views/nowhere.js"))["status"] == 404);
  // The files, each with its documented media type.
  for (const std::string file : {"/flow.csv", "/flow.vtk", "/trajectory.dump"})
    CHECK_FALSE(
        expect_documented("GET", "/v1/jobs/{id}" + file, c.Get((base + file).c_str())).get<std::string>().empty());
  for (const std::string suffix : {"dump", "vtk", "csv"}) {
    const std::string path = "/v1/jobs/{id}/snapshots/{n}." + suffix;
    CHECK_FALSE(
        expect_documented("GET", path, c.Get((base + "/snapshots/1." + suffix).c_str())).get<std::string>().empty());
    CHECK(expect_documented("GET", path, c.Get((base + "/snapshots/x." + suffix).c_str()))["status"] == 400);
    CHECK(expect_documented("GET", path, c.Get((base + "/snapshots/99." + suffix).c_str()))["status"] == 404);
  }
  const httplib::Headers csv = {{"Accept", "text/csv"}};
  CHECK(expect_documented("GET", "/v1/jobs/{id}/flow", c.Get((base + "/flow").c_str(), csv))
            .get<std::string>()
            .starts_with("X,Y,"));
  CHECK(expect_documented("GET", "/v1/jobs/{id}/snapshots/{n}", c.Get((base + "/snapshots/1").c_str(), csv))
            .get<std::string>()
            .starts_with("id,x,y,vx,vy,radius,psi6\n"));
  CHECK(expect_documented("GET", "/v1/jobs.csv", c.Get("/v1/jobs.csv?state=succeeded"))
            .get<std::string>()
            .starts_with("id,"));
  CHECK(expect_documented("GET", "/v1/jobs.csv", c.Get("/v1/jobs.csv?state=sleeping"))["status"] == 400);
  CHECK(expect_documented("GET", "/v1/jobs/{id}/trajectory.dump",
                          c.Get("/v1/jobs/feedbeef/trajectory.dump"))["status"] == 404);

  // The parameter list agrees with JobParams.
  const json params = expect_documented("GET", "/v1/params", c.Get("/v1/params"));
  CHECK(params["params"].size() == component("JobParams")["properties"].size());
  for (const json& p : params["params"]) {
    INFO(p["name"]);
    const json& documented = component("JobParams")["properties"][p["name"].get<std::string>()];
    CHECK(p["type"] == documented["type"]);
    CHECK(p["default"] == documented.value("default", json(nullptr)));
    for (const char* key : {"minimum", "exclusiveMinimum", "maximum", "exclusiveMaximum", "enum"}) {
      CHECK_MESSAGE(p.contains(key) == documented.contains(key), key);
      if (p.contains(key)) CHECK_MESSAGE(p[key] == documented[key], key);
    }
  }

  // Problems, each as documented for its route and status.
  const json invalid = expect_documented(
      "POST", "/v1/jobs", post_json(c, "/v1/jobs", R"({"gamma": -1, "particles": "many", "colour": "red"})"));
  CHECK(invalid["status"] == 400);
  CHECK(invalid["errors"].size() == 3);
  const json not_object = expect_documented("POST", "/v1/jobs", post_json(c, "/v1/jobs", "[1, 2]"));
  CHECK(not_object["errors"].size() == 1);
  expect_documented("POST", "/v1/jobs", post_json(c, "/v1/jobs", "{\"gamma\": "));
  CHECK(expect_documented("POST", "/v1/jobs",
                          c.Post("/v1/jobs", "gamma=1.44", "application/x-www-form-urlencoded"))["status"] == 415);
  // Each on a connection of its own: the server answers before reading the body.
  auto c413 = service.client();
  CHECK(expect_documented("POST", "/v1/jobs",
                          post_json(c413, "/v1/jobs", "{\"seed\": 1" + std::string(70'000, ' ') + "}"))["status"] ==
        413);
  // The chunked body is written with the headers: a client that streams it
  // after them may find the connection closed by the 411 (see the report).
  auto c411 = service.client();
  const auto chunked =
      c411.Post("/v1/jobs", {{"Transfer-Encoding", "chunked"}}, "2\r\n{}\r\n0\r\n\r\n", "application/json");
  CHECK(expect_documented("POST", "/v1/jobs", chunked)["status"] == 411);
  expect_documented("POST", "/v1/jobs", post_json(c, "/v1/jobs", short_run, {{"Idempotency-Key", "k-1"}}));
  const json replay =
      expect_documented("POST", "/v1/jobs", post_json(c, "/v1/jobs", short_run, {{"Idempotency-Key", "k-1"}}));
  CHECK(expect_documented("POST", "/v1/jobs",
                          post_json(c, "/v1/jobs", R"({"seed": 9})", {{"Idempotency-Key", "k-1"}}))["status"] == 422);
  CHECK(expect_documented(
            "POST", "/v1/jobs",
            post_json(c, "/v1/jobs", short_run, {{"Idempotency-Key", std::string(300, 'k')}}))["status"] == 400);

  CHECK(expect_documented("GET", "/v1/jobs", c.Get("/v1/jobs?limit=0"))["errors"][0]["field"] == "limit");
  CHECK(expect_documented("GET", "/v1/jobs", c.Get("/v1/jobs?state=sleeping"))["status"] == 400);
  CHECK(expect_documented("GET", "/v1/jobs", c.Put("/v1/jobs", "{}", "application/json"))["status"] == 405);
  CHECK(expect_documented("GET", "/v1/jobs/{id}", c.Get("/v1/jobs/feedbeef"))["status"] == 404);
  CHECK(expect_documented("GET", "/v1/jobs/{id}/snapshots/{n}", c.Get((base + "/snapshots/x").c_str()))["status"] ==
        400);
  CHECK(expect_documented("GET", "/v1/jobs/{id}/snapshots/{n}", c.Get((base + "/snapshots/99").c_str()))["status"] ==
        404);
  CHECK(expect_documented("GET", "/v1/jobs/{id}/snapshots", c.Get("/v1/jobs/feedbeef/snapshots"))["status"] == 404);
  CHECK(expect_documented("POST", "/v1/jobs/{id}:cancel", c.Post((base + ":cancel").c_str()))["status"] == 409);

  // Cancel and delete: a long run, cancelled at once, then its data are 409.
  const json long_job = expect_documented("POST", "/v1/jobs", post_json(c, "/v1/jobs", long_run));
  const std::string long_base = "/v1/jobs/" + long_job["id"].get<std::string>();
  expect_documented("POST", "/v1/jobs/{id}:cancel", c.Post((long_base + ":cancel").c_str()));
  wait_for(c, long_job["id"], {"cancelled"}, 10);
  CHECK(expect_documented("GET", "/v1/jobs/{id}/result", c.Get((long_base + "/result").c_str()))["status"] == 409);
  CHECK(expect_documented("GET", "/v1/jobs/{id}/flow", c.Get((long_base + "/flow").c_str()))["status"] == 409);
  expect_documented("DELETE", "/v1/jobs/{id}", c.Delete(long_base.c_str()));
  CHECK(expect_documented("DELETE", "/v1/jobs/{id}", c.Delete(long_base.c_str()))["status"] == 404);
  // The replayed job runs too; wait so the service stops quickly.
  wait_for(c, replay["id"], {"succeeded", "failed"});
}

TEST_CASE("401 without the token, 503 when the queue is full, as documented") {
  test::TempDir dir;
  test::ServiceConfig config;
  config.http.token = "s3cret-token-0123456789";
  config.limits.max_queued = 0;
  test::Service service(dir.file("jobs.db"), config);
  auto c = service.client();
  expect_documented("GET", "/healthz", c.Get("/healthz"));
  for (const char* path : {"/v1/jobs", "/metrics", "/openapi.yaml"})
    CHECK(expect_documented("GET", path, c.Get(path))["status"] == 401);
  CHECK(expect_documented("POST", "/v1/jobs", post_json(c, "/v1/jobs", short_run))["status"] == 401);
  const httplib::Headers auth = {{"Authorization", "Bearer s3cret-token-0123456789"}};
  const json full = expect_documented("POST", "/v1/jobs", post_json(c, "/v1/jobs", short_run, auth));
  CHECK(full["status"] == 503);
  expect_documented("GET", "/v1/jobs", c.Get("/v1/jobs", auth));
}

TEST_CASE("a sweep, its list, its pictures and its cancel carry exactly the documented fields") {
  test::TempDir dir;
  test::Service service(dir.file("jobs.db"));
  auto c = service.client();
  const std::string body =
      R"({"base": {"periods_transient": 2, "periods_measure": 4, "snapshot_every": 0}, "gamma": [1.2, 1.6], "seeds": 1})";
  const json created = expect_documented("POST", "/v1/sweeps", post_json(c, "/v1/sweeps", body));
  REQUIRE(created["id"].is_string());
  const std::string base = "/v1/sweeps/" + created["id"].get<std::string>();
  CHECK(created["progress"]["jobs_total"] == 2);

  json sweep;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  do {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    sweep = body_of(c.Get(base.c_str()));
  } while ((sweep["state"] == "queued" || sweep["state"] == "running") && std::chrono::steady_clock::now() < deadline);
  REQUIRE(sweep["state"] == "succeeded");
  sweep = expect_documented("GET", "/v1/sweeps/{id}", c.Get(base.c_str()));
  REQUIRE(sweep["curves"].size() == 1);
  CHECK(sweep["curves"][0]["points"].size() == 2);
  CHECK(sweep["curves"][0]["gamma_c"].is_object());
  for (const json& point : sweep["curves"][0]["points"])
    for (const json& id : point["jobs"])
      CHECK(expect_documented("GET", "/v1/jobs/{id}",
                              c.Get(("/v1/jobs/" + id.get<std::string>()).c_str()))["sweep_id"] == created["id"]);

  const json list = expect_documented("GET", "/v1/sweeps", c.Get("/v1/sweeps"));
  REQUIRE(list["sweeps"].size() == 1);
  CHECK_FALSE(list["sweeps"][0].contains("curves"));
  CHECK(expect_documented("GET", "/v1/sweeps", c.Get("/v1/sweeps?limit=1000"))["status"] == 400);
  for (const std::string picture : {"/J.svg", "/R.svg"})
    expect_documented("GET", "/v1/sweeps/{id}" + picture, c.Get((base + picture).c_str()));
  CHECK(expect_documented("GET", "/v1/sweeps/{id}/table.csv", c.Get((base + "/table.csv").c_str()))
            .get<std::string>()
            .starts_with("kind,gamma,seed,"));
  CHECK(expect_documented("GET", "/v1/sweeps/{id}/table.csv", c.Get("/v1/sweeps/feedbeef/table.csv"))["status"] == 404);
  expect_documented("POST", "/v1/sweeps/{id}:cancel", c.Post((base + ":cancel").c_str()));

  // Problems.
  CHECK(expect_documented("POST", "/v1/sweeps",
                          post_json(c, "/v1/sweeps", R"({"gamma": {"from": 2, "to": 1, "step": 0.1}})"))["status"] ==
        400);
  CHECK(expect_documented("POST", "/v1/sweeps",
                          post_json(c, "/v1/sweeps", R"({"base": {"colour": 1}, "seeds": 2})"))["status"] == 400);
  CHECK(expect_documented("POST", "/v1/sweeps",
                          c.Post("/v1/sweeps", "seeds=2", "application/x-www-form-urlencoded"))["status"] == 415);
  CHECK(expect_documented("GET", "/v1/sweeps/{id}", c.Get("/v1/sweeps/feedbeef"))["status"] == 404);
  CHECK(expect_documented("POST", "/v1/sweeps/{id}:cancel", c.Post("/v1/sweeps/feedbeef:cancel"))["status"] == 404);
  CHECK(expect_documented("GET", "/v1/sweeps/{id}/J.svg", c.Get("/v1/sweeps/feedbeef/J.svg"))["status"] == 404);
}

TEST_CASE("an onset study, its list and its cancel carry exactly the documented fields") {
  test::TempDir dir;
  test::Service service(dir.file("jobs.db"));
  auto c = service.client();
  const std::string body = R"({"base": {"periods_transient": 2, "periods_measure": 20, "snapshot_every": 0},
                               "gamma": {"from": 1.0, "to": 2.5, "points": 3}, "seeds": 1, "runs_per_round": 1,
                               "tolerance": 0.1, "budget": {"max_runs": 5, "max_particle_steps": 1e12}})";
  const json created = expect_documented("POST", "/v1/onsets", post_json(c, "/v1/onsets", body));
  REQUIRE(created["id"].is_string());
  const std::string base = "/v1/onsets/" + created["id"].get<std::string>();
  json onset;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  do {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    onset = body_of(c.Get(base.c_str()));
  } while ((onset["state"] == "queued" || onset["state"] == "running") && std::chrono::steady_clock::now() < deadline);
  REQUIRE(onset["state"] == "succeeded");
  onset = expect_documented("GET", "/v1/onsets/{id}", c.Get(base.c_str()));
  CHECK_FALSE(onset["history"].empty());
  const json list = expect_documented("GET", "/v1/onsets", c.Get("/v1/onsets"));
  REQUIRE(list["onsets"].size() == 1);
  CHECK(expect_documented("GET", "/v1/onsets", c.Get("/v1/onsets?limit=0"))["status"] == 400);
  expect_documented("POST", "/v1/onsets/{id}:cancel", c.Post((base + ":cancel").c_str()));

  CHECK(expect_documented("POST", "/v1/onsets",
                          post_json(c, "/v1/onsets", R"({"gamma": {"from": 2, "to": 1}})"))["status"] == 400);
  CHECK(expect_documented("POST", "/v1/onsets",
                          c.Post("/v1/onsets", "seeds=2", "application/x-www-form-urlencoded"))["status"] == 415);
  CHECK(expect_documented("GET", "/v1/onsets/{id}", c.Get("/v1/onsets/feedbeef"))["status"] == 404);
  CHECK(expect_documented("POST", "/v1/onsets/{id}:cancel", c.Post("/v1/onsets/feedbeef:cancel"))["status"] == 404);
}
