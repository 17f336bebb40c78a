// libFuzzer target: bytes -> api::JobService::create (or, with the first
// byte's top bit, api::SweepService::create) on a real store (a SQLite file
// on tmpfs, default job limits, at most 50 children a sweep), with and
// without an Idempotency-Key.
// The first byte picks the key: none, one taken from the input, one of four
// fixed keys shared by every input (so the same key meets other bodies: 200
// or 422), or a fresh key sent twice (the second reply must be the same job).
// Every reply must be 201/200/400/415/422/503; an error a problem with type,
// title, status and detail; an accepted job must be stored, readable, and
// its parameters must parse again as the worker will parse them.

#include "api/json_codec.hpp"
#include "common.hpp"

#include <cstddef>
#include <cstdint>
#include <string>

using namespace grainflow;
using nlohmann::json;

namespace {

struct World {
  fuzz::DirGuard dir{fuzz::fresh_dir("fuzz-create")};
  store::JobStore store{dir.path + "/jobs.db"};
  int submitted = 0;
  api::JobService jobs{store, api::Limits{}, [this] { ++submitted; }, [](const std::string&) {}};
  api::SweepService sweeps{store, api::Limits{}, api::SweepLimits{50}, [this] { ++submitted; },
                           [](const std::string&) {}};
  std::uint64_t counter = 0;
};

World& world() {
  static World* w = new World;  // never destroyed: libFuzzer may exit from any thread
  return *w;
}

const std::initializer_list<int> allowed = {201, 200, 400, 415, 422, 503};

void check_accepted(World& w, const api::Reply& r, const std::string& context) {
  FUZZ_CHECK(r.body.contains("id") && r.body["id"].is_string(), context);
  const std::string id = r.body["id"];
  bool location = false;
  for (const auto& [name, value] : r.headers) location = location || (name == "Location" && value == "/v1/jobs/" + id);
  FUZZ_CHECK(location, context + ": no Location header");
  const api::Reply got = w.jobs.get(id);
  FUZZ_CHECK(got.status == 200, context + ": the acknowledged job " + id + " is not there");
  FUZZ_CHECK(got.body == r.body, context + ": GET differs from the create reply");
  const api::ParsedParams again = api::params_from_json(r.body["params"]);
  FUZZ_CHECK(again.errors.empty(), context + ": accepted parameters do not parse again: " + r.body["params"].dump());
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  World& w = world();
  const std::uint8_t mode = size ? data[0] : 0;
  std::string rest = size ? std::string(reinterpret_cast<const char*>(data) + 1, size - 1) : std::string();

  std::optional<std::string> key;
  bool twice = false;
  switch (mode & 3) {
    case 0: break;
    case 1: {  // the key is the input up to the first newline
      const auto nl = rest.find('\n');
      key = rest.substr(0, nl);
      rest = nl == std::string::npos ? std::string() : rest.substr(nl + 1);
      break;
    }
    case 2: key = "shared-key-" + std::to_string((mode >> 2) & 3); break;
    case 3:
      key = "fresh-" + std::to_string(++w.counter);
      twice = true;
      break;
  }
  const std::string context = "create(" + json(rest).dump(-1, ' ', false, json::error_handler_t::replace) + ")";

  const bool sweep = mode & 0x80;
  const auto create = [&] { return sweep ? w.sweeps.create(rest, key) : w.jobs.create(rest, key); };
  const int before = w.submitted;
  const api::Reply r = create();
  fuzz::check_reply(r, allowed, context);
  FUZZ_CHECK((w.submitted > before) == (r.status == 201), context + ": workers woken iff a job was created");
  if ((r.status == 201 || r.status == 200) && !sweep) check_accepted(w, r, context);
  if ((r.status == 201 || r.status == 200) && sweep) {
    FUZZ_CHECK(r.body.contains("id") && r.body["id"].is_string(), context);
    const api::Reply got = w.sweeps.get(r.body["id"]);
    fuzz::check_reply(got, {200}, context + ": the acknowledged sweep");
  }

  if (twice && r.status == 201) {
    const api::Reply again = create();
    fuzz::check_reply(again, allowed, context + " again");
    FUZZ_CHECK(again.status == 200 && again.body["id"] == r.body["id"],
               context + ": the same key and body made another job");
  }
  // Keep the queue short (default max_queued 1000) so later inputs still
  // reach the insert; jobs with a shared key stay for the next inputs.
  if (r.status == 201 && (mode & 3) != 2) {
    if (sweep)
      fuzz::check_reply(w.sweeps.cancel(r.body["id"]), {200}, context + ": cancel");  // children leave the queue
    else w.store.delete_job(r.body["id"]);
  }
  return 0;
}
