#pragma once
// Shared by the libFuzzer targets: a store in a fresh directory and the
// checks every reply must pass.

#include "api/jobs.hpp"
#include "api/sweeps.hpp"
#include "store/job_store.hpp"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <unistd.h>
#include <vector>

namespace grainflow::fuzz {

[[noreturn]] inline void fail(const std::string& what) {
  std::fprintf(stderr, "fuzz check failed: %s\n", what.c_str());
  std::abort();
}

#define FUZZ_CHECK(cond, what)                                                \
  do {                                                                        \
    if (!(cond)) ::grainflow::fuzz::fail(std::string(#cond) + ": " + (what)); \
  } while (0)

// A directory for the database, on tmpfs when there is one: SQLite syncs
// every commit, which on a disk would make a run of creates crawl.
inline std::string fresh_dir(const char* name) {
  std::filesystem::path base =
      std::filesystem::exists("/dev/shm") ? "/dev/shm" : std::filesystem::temp_directory_path();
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

// What every reply of the API must look like: a status it may give, and a
// problem with type, title, status and detail when it is an error. A body
// may echo invalid UTF-8 (a parse error quoting the request, an index): the
// server serialises it as here, replacing such bytes (fuzz/README.md, bug 1).
inline void check_reply(const api::Reply& r, std::initializer_list<int> allowed, const std::string& context) {
  const std::string text = r.body.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  bool ok = false;
  for (int s : allowed) ok = ok || r.status == s;
  FUZZ_CHECK(ok, context + ": status " + std::to_string(r.status) + " " + text);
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
