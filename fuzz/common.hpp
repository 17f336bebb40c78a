#pragma once
// Shared by the libFuzzer targets: a store in a fresh directory, the checks
// every reply must pass, and the guards for known bugs not yet fixed.
//
// A known bug found by fuzzing is listed in fuzz/README.md and guarded here
// so that the short CI fuzz run keeps looking for new ones. Set
// GRAINFLOW_FUZZ_STRICT=1 to take the guards off and reproduce the bugs.

#include "api/jobs.hpp"
#include "api/sweeps.hpp"
#include "store/job_store.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <memory>
#include <string>
#include <unistd.h>
#include <vector>

namespace grainflow::fuzz {

using nlohmann::json;

[[noreturn]] inline void fail(const std::string& what) {
  std::fprintf(stderr, "fuzz check failed: %s\n", what.c_str());
  std::abort();
}

#define FUZZ_CHECK(cond, what)                                              \
  do {                                                                      \
    if (!(cond)) ::grainflow::fuzz::fail(std::string(#cond) + ": " + (what)); \
  } while (0)

inline bool strict() {
  static const bool on = [] {
    const char* v = std::getenv("GRAINFLOW_FUZZ_STRICT");
    return v && *v && std::string(v) != "0";
  }();
  return on;
}

// A directory for the database, on tmpfs when there is one: SQLite syncs
// every commit, which on a disk would make a run of creates crawl.
inline std::string fresh_dir(const char* name) {
  std::filesystem::path base = std::filesystem::exists("/dev/shm") ? "/dev/shm" : std::filesystem::temp_directory_path();
  const std::filesystem::path dir = base / (std::string("grainflow-") + name + "-" + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  // The fuzzer's state is never destroyed (threads may outlive main), so the
  // directory goes at exit; after a crash it stays for the post-mortem.
  static std::vector<std::string> dirs;
  if (dirs.empty())
    std::atexit([] {
      std::error_code ignored;
      for (const std::string& d : dirs) std::filesystem::remove_all(d, ignored);
    });
  dirs.push_back(dir.string());
  return dir.string();
}

struct DirGuard {
  std::string path;
};

inline bool valid_utf8(const std::string& s) {
  std::size_t i = 0;
  while (i < s.size()) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    std::size_t extra;
    std::uint32_t cp;
    if (c < 0x80) { ++i; continue; }
    else if (c >= 0xc2 && c <= 0xdf) { extra = 1; cp = c & 0x1f; }
    else if ((c & 0xf0) == 0xe0) { extra = 2; cp = c & 0x0f; }
    else if (c >= 0xf0 && c <= 0xf4) { extra = 3; cp = c & 0x07; }
    else return false;
    if (i + extra >= s.size()) return false;
    for (std::size_t k = 1; k <= extra; ++k) {
      const unsigned char t = static_cast<unsigned char>(s[i + k]);
      if ((t & 0xc0) != 0x80) return false;
      cp = (cp << 6) | (t & 0x3f);
    }
    if ((extra == 2 && cp < 0x800) || (extra == 3 && (cp < 0x10000 || cp > 0x10ffff)) ||
        (cp >= 0xd800 && cp <= 0xdfff))
      return false;
    i += extra + 1;
  }
  return true;
}

// Known bug 2 (fuzz/README.md): sim::derive computes columns = int(floor(width /
// diameter)) without a bound, so a width/diameter beyond INT_MAX (allowed by the
// ranges, e.g. width 1e6 with diameter 1e-4) is undefined behaviour inside
// sim::validate. True when the document would hit it.
inline bool hits_columns_overflow(const json& doc) {
  if (!doc.is_object()) return false;
  auto number = [&](const char* key, double fallback) {
    const auto it = doc.find(key);
    return it != doc.end() && it->is_number() ? it->get<double>() : fallback;
  };
  const double width = number("width", 26), diameter = number("diameter", 2);
  return diameter > 0 && width > 0 && width / diameter >= 2147483647.0;
}

// What every reply of the API must look like: a status it may give, a body
// the server can serialise (an invalid UTF-8 string makes json::dump throw),
// and a problem with type, title, status and detail when it is an error.
inline void check_reply(const api::Reply& r, std::initializer_list<int> allowed, const std::string& context) {
  bool ok = false;
  for (int s : allowed) ok = ok || r.status == s;
  FUZZ_CHECK(ok, context + ": status " + std::to_string(r.status) + " " + r.body.dump(-1, ' ', false, json::error_handler_t::replace));
  std::string text;
  try {
    text = r.body.dump();
  } catch (const json::exception& e) {
    // Known bug 1 (fuzz/README.md): a reply that echoes invalid UTF-8 (a
    // parse error quoting the body, an index) cannot be serialised.
    if (strict()) fail(context + ": the reply body cannot be serialised: " + e.what());
    text = r.body.dump(-1, ' ', false, json::error_handler_t::replace);
  }
  if (r.status == 204) return;
  if (r.status < 400 && !r.content_type.empty()) {
    FUZZ_CHECK(!r.text.empty(), context + ": an empty " + r.content_type + " body");
    return;
  }
  if (r.status >= 400) {
    FUZZ_CHECK(r.body.is_object(), context);
    for (const char* key : {"type", "title", "detail"})
      FUZZ_CHECK(r.body.contains(key) && r.body[key].is_string() && !r.body[key].get<std::string>().empty(),
                 context + ": problem without " + key + ": " + text);
    FUZZ_CHECK(r.body.contains("status") && r.body["status"] == r.status, context + ": " + text);
    FUZZ_CHECK(r.body["type"].get<std::string>().starts_with("https://grainflow.dev/problems/"), context + ": " + text);
  }
}

}  // namespace grainflow::fuzz
