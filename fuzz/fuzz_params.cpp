// libFuzzer target: bytes -> json::parse -> api::params_from_json, then for
// accepted parameters sim::validate, derive, with_defaults and snapshot_count.
// Nothing may crash, throw or be undefined, and what is accepted must stay
// accepted after the round trip a job makes through the store (the worker
// parses the stored params_json again before running it).

#include "api/json_codec.hpp"
#include "common.hpp"
#include "sim/params.hpp"
#include "sim/run.hpp"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

using namespace grainflow;
using nlohmann::json;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const json doc = json::parse(text, nullptr, /*allow_exceptions=*/false);

  const api::ParsedParams parsed = api::params_from_json(doc);
  for (const sim::FieldError& e : parsed.errors) {
    FUZZ_CHECK(!e.message.empty(), "an error without a message for field '" + e.field + "'");
    (void)api::field_errors_to_json(parsed.errors).dump(-1, ' ', false, json::error_handler_t::replace);
  }
  if (!parsed.errors.empty()) return 0;

  FUZZ_CHECK(sim::validate(parsed.params).empty(), text);
  const sim::Derived d = sim::derive(parsed.params);
  FUZZ_CHECK(d.columns >= 1, text);
  FUZZ_CHECK(std::isfinite(d.k) && d.k > 0 && std::isfinite(d.dt_max) && d.dt_max > 0, text);
  (void)api::derived_to_json(d).dump();

  const sim::Params full = sim::with_defaults(parsed.params);
  FUZZ_CHECK(sim::validate(full).empty(), "with_defaults made invalid parameters from " + text);
  const int snapshots = sim::snapshot_count(full);
  FUZZ_CHECK(snapshots >= 1, text);

  // What the store keeps and the worker reads back.
  const std::string stored = api::params_to_json(full).dump();
  const api::ParsedParams again = api::params_from_json(json::parse(stored));
  FUZZ_CHECK(again.errors.empty(),
             "stored parameters " + stored + " do not parse back: " +
                 (again.errors.empty() ? "" : again.errors[0].field + " " + again.errors[0].message));
  FUZZ_CHECK(api::params_to_json(again.params).dump() == stored, "the round trip changed " + stored);
  return 0;
}
