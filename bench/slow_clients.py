#!/usr/bin/env python3
"""How many slow connections the service holds while /healthz still answers
fast (docs/reliability.md, "Slow and flooding clients").

    bench/slow_clients.py path/to/grainflow [N ...]        (default 200 1000 2000 4000)
    bench/slow_clients.py --url http://127.0.0.1:8080 [N ...]   (a running service or proxy)

For each N: opens N connections on loopback that send a request head one
byte a second (half GETs, half POST heads), waits 2 s, then times 20
`GET /healthz` on fresh connections while the slow ones keep trickling, and
prints the median and the slowest. Needs N + ~100 file descriptors.
"""
import os
import resource
import socket
import sys
import tempfile
import time
import urllib.parse

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests"))
from grainflow_process import Node  # noqa: E402
from slow_heads import SlowHeads  # noqa: E402


def healthz_ms(host, port):
    t0 = time.perf_counter()
    with socket.create_connection((host, port), timeout=15) as s:
        s.sendall(b"GET /healthz HTTP/1.1\r\nHost: b\r\nConnection: close\r\n\r\n")
        data = b""
        while True:
            chunk = s.recv(4096)
            if not chunk:
                break
            data += chunk
    ms = (time.perf_counter() - t0) * 1e3
    return ms, data.startswith(b"HTTP/1.1 200")


def measure(host, port, n):
    heads = [b"POST /v1/jobs HTTP/1.1\r\nHost: b\r\nContent-Type: application/json\r\nX-Slow: ",
             b"GET /healthz HTTP/1.1\r\nHost: b\r\nX-Slow: "]
    with SlowHeads(host, port, n, heads, 1) as slow_heads:
        time.sleep(2)
        times, ok = [], 0
        for _ in range(20):
            ms, good = healthz_ms(host, port)
            times.append(ms)
            ok += good
            time.sleep(0.05)
    slow = slow_heads.sockets
    alive = 0
    for s in slow:
        s.setblocking(False)
        try:
            s.recv(1)  # an answer or a close: not held
        except BlockingIOError:
            alive += 1  # nothing to read, not closed: still held
        except OSError:
            pass
        s.close()
    times.sort()
    print(f"{n:6d} slow connections ({alive} still open after): /healthz {ok}/20 ok, "
          f"median {times[10]:.1f} ms, slowest {times[-1]:.1f} ms", flush=True)


def main():
    args = sys.argv[1:]
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    resource.setrlimit(resource.RLIMIT_NOFILE, (hard, hard))
    server = None
    if args and args[0] == "--url":
        u = urllib.parse.urlparse(args[1])
        host, port = u.hostname, u.port
        counts = [int(a) for a in args[2:]] or [200, 1000, 2000, 4000]
    else:
        binary = os.path.abspath(args[0])
        counts = [int(a) for a in args[1:]] or [200, 1000, 2000, 4000]
        tmp = tempfile.mkdtemp()
        server = Node(binary, ["serve", "--port", "0", "--db", os.path.join(tmp, "b.db"), "--workers", "1",
                               "--max-connections", str(max(counts) + 100), "--request-timeout", "60"],
                      os.path.join(tmp, "server.log"), "slow_clients")
        u = urllib.parse.urlparse(server.url)
        host, port = u.hostname, u.port
    try:
        for n in counts:
            measure(host, port, n)
    finally:
        if server:
            server.stop()


if __name__ == "__main__":
    main()
