-- wrk script for bench/load.sh: mostly GET /v1/jobs/{id} status polls, and one
-- POST /v1/jobs of a small run every GF_POST_EVERY requests. Collects the ids
-- the server acknowledged (201) and writes them, with counts, to GF_OUT.

local ids = {}
for id in string.gmatch(os.getenv("GF_POLL_IDS") or "", "[^,]+") do ids[#ids + 1] = id end
local post_every = tonumber(os.getenv("GF_POST_EVERY") or "200")
local small_run = '{"particles": 10, "periods_transient": 1, "periods_measure": 1, "snapshot_every": 0}'
local threads = {}

function setup(thread)
  thread:set("thread_index", #threads)
  threads[#threads + 1] = thread
end

function init(args)
  n = 0
  polls, posts = 0, 0
  acked = ""            -- ids of 201 responses, one a line
  created, refused, poll_ok, other = 0, 0, 0, 0
  post_headers = { ["Content-Type"] = "application/json" }
  post_request = wrk.format("POST", "/v1/jobs", post_headers, small_run)
  poll_requests = {}
  for i, id in ipairs(ids) do poll_requests[i] = wrk.format("GET", "/v1/jobs/" .. id) end
end

function request()
  n = n + 1
  if n % post_every == 0 then
    posts = posts + 1
    return post_request
  end
  polls = polls + 1
  return poll_requests[(n % #poll_requests) + 1]
end

function response(status, headers, body)
  if status == 201 then
    created = created + 1
    local id = string.match(body, '"id":"([%w_-]+)"')
    if id then acked = acked .. id .. "\n" end
  elseif status == 200 then
    poll_ok = poll_ok + 1
  elseif status == 503 then
    refused = refused + 1
  else
    other = other + 1
  end
end

function done(summary, latency, requests)
  local out = io.open(os.getenv("GF_OUT"), "w")
  local t = { polls = 0, posts = 0, created = 0, refused = 0, poll_ok = 0, other = 0 }
  for _, thread in ipairs(threads) do
    for k, _ in pairs(t) do t[k] = t[k] + (thread:get(k) or 0) end
    out:write(thread:get("acked") or "")
  end
  out:close()
  local counts = io.open(os.getenv("GF_OUT") .. ".posts", "w")
  counts:write(t.posts, "\n")
  counts:close()
  local seconds = summary.duration / 1e6
  local e = summary.errors
  io.write(string.format("requests %d in %.1f s: %.0f req/s; polls %.0f/s (%d), posts %d (201: %d, 503: %d)\n",
    summary.requests, seconds, summary.requests / seconds, t.polls / seconds, t.polls, t.posts, t.created, t.refused))
  io.write(string.format("latency p50 %.2f ms, p90 %.2f ms, p99 %.2f ms, max %.2f ms\n",
    latency:percentile(50) / 1e3, latency:percentile(90) / 1e3, latency:percentile(99) / 1e3, latency.max / 1e3))
  io.write(string.format("errors: non-2xx %d (other than 200/201/503: %d), connect %d, read %d, write %d, timeout %d\n",
    e.status, t.other, e.connect, e.read, e.write, e.timeout))
end
