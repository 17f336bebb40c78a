#pragma once
// RFC 9457 problem details: every error the API returns has this shape.

#include <nlohmann/json.hpp>

#include <optional>
#include <string>

namespace grainflow::api {

struct Problem {
  Problem(int status, std::string title, std::string detail, nlohmann::json errors = nullptr)
      : status(status), title(std::move(title)), detail(std::move(detail)), errors(std::move(errors)) {}

  int status;
  std::string title;               // short, the same for every problem of this kind
  std::string detail;              // this occurrence, in words a user can act on
  nlohmann::json errors;           // [{field, message}] for validation problems, or null
  std::optional<int> retry_after;  // seconds, for 503 and 429
  // For a failure of the service: the same id is in its log line with the
  // full text, which the client does not see.
  std::optional<std::string> request_id;
};

// The problem's `type` is a stable URI derived from its title, e.g.
// "https://grainflow.dev/problems/validation-failed"; `instance` is the
// request path.
nlohmann::json problem_to_json(const Problem&, const std::string& instance);

// The title of a problem that has only its status, as HTTP names it.
std::string status_title(int status);

Problem bad_request(std::string detail);
Problem not_found(std::string detail);
Problem conflict(std::string detail);

}  // namespace grainflow::api
