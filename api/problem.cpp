#include "api/problem.hpp"

#include <cctype>

namespace grainflow::api {

namespace {

std::string slug(const std::string& title) {
  std::string s;
  for (char c : title) {
    if (std::isalnum(static_cast<unsigned char>(c))) s += char(std::tolower(static_cast<unsigned char>(c)));
    else if (!s.empty() && s.back() != '-') s += '-';
  }
  while (!s.empty() && s.back() == '-') s.pop_back();
  return s;
}

}  // namespace

nlohmann::json problem_to_json(const Problem& p, const std::string& instance) {
  nlohmann::json j = {{"type", "https://grainflow.dev/problems/" + slug(p.title)},
                      {"title", p.title},
                      {"status", p.status},
                      {"detail", p.detail},
                      {"instance", instance}};
  if (!p.errors.is_null()) j["errors"] = p.errors;
  if (p.request_id) j["request_id"] = *p.request_id;
  return j;
}

std::string status_title(int status) {
  switch (status) {
    case 400: return "Bad request";
    case 401: return "Unauthorized";
    case 404: return "Not found";
    case 405: return "Method not allowed";
    case 408: return "Request timeout";
    case 411: return "Length required";
    case 413: return "Payload too large";
    case 414: return "URI too long";
    case 415: return "Unsupported media type";
    case 416: return "Range not satisfiable";
    case 431: return "Request header fields too large";
    default: return status >= 500 ? "Internal error" : "Error";
  }
}

Problem bad_request(std::string detail) { return {400, "Bad request", std::move(detail)}; }
Problem not_found(std::string detail) { return {404, "Not found", std::move(detail)}; }
Problem conflict(std::string detail) { return {409, "Conflict", std::move(detail)}; }

}  // namespace grainflow::api
