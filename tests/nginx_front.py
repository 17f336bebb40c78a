#!/usr/bin/env python3
"""The deployment the README recommends: Debian's nginx in front of the real
service, with deploy/nginx.conf (its listen port, upstream port and
timeouts replaced for a quick test), on loopback.

    tests/nginx_front.py path/to/grainflow      (ctest -R nginx_front)

- /healthz and a job POST pass through.
- 200 connections sending a request head one byte every 200 ms from one
  address are held by nginx; /healthz and a POST on fresh connections are
  answered meanwhile (the slowest is printed).
- client_header_timeout (2 s here) closes a head that does not arrive.
- limit_conn: of 60 connections from one address with a slow body, those
  beyond the limit (32) are refused 429 at once; another address
  (127.0.0.2) is served meanwhile.
"""
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

from grainflow_process import Node
from slow_heads import SlowHeads

HERE = os.path.dirname(os.path.abspath(__file__))
CONF = os.path.join(HERE, "..", "deploy", "nginx.conf")


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def request(port, raw, source="127.0.0.1", timeout=10):
    """Sends raw on a fresh connection; returns (status, milliseconds)."""
    t0 = time.perf_counter()
    with socket.create_connection(("127.0.0.1", port), timeout=timeout, source_address=(source, 0)) as s:
        s.sendall(raw)
        data = b""
        while True:
            chunk = s.recv(65536)
            if not chunk:
                break
            data += chunk
    ms = (time.perf_counter() - t0) * 1e3
    m = re.match(rb"HTTP/1\.[01] (\d{3})", data)
    return (int(m.group(1)) if m else 0), ms


HEALTHZ = b"GET /healthz HTTP/1.1\r\nHost: t\r\nConnection: close\r\n\r\n"
JOB = b'{"periods_transient": 1, "periods_measure": 2, "snapshot_every": 0}'
POST = (b"POST /v1/jobs HTTP/1.1\r\nHost: t\r\nConnection: close\r\nContent-Type: application/json\r\n"
        b"Content-Length: " + str(len(JOB)).encode() + b"\r\n\r\n" + JOB)


def fail(message):
    sys.exit("nginx_front: " + message)


def main():
    binary = os.path.abspath(sys.argv[1])
    nginx = shutil.which("nginx") or "/usr/sbin/nginx"
    if not os.path.exists(nginx):
        fail("nginx is not installed (tools/install-deps.sh installs nginx-light)")
    tmp = tempfile.mkdtemp(prefix="grainflow-nginx-")
    procs = []
    try:
        service = Node(binary, ["serve", "--port", "0", "--db", os.path.join(tmp, "g.db"), "--workers", "1"],
                       os.path.join(tmp, "service.log"), "nginx_front")
        procs.append(service.proc)
        upstream = int(re.search(r":(\d+)$", service.url).group(1))

        port = free_port()
        site = open(CONF).read()
        site = re.sub(r"listen 80;", f"listen 127.0.0.1:{port};", site)
        site = re.sub(r"server 127\.0\.0\.1:8080;", f"server 127.0.0.1:{upstream};", site)
        site = re.sub(r"client_header_timeout 10s;", "client_header_timeout 2s;", site)
        site = re.sub(r"client_body_timeout 10s;", "client_body_timeout 2s;", site)
        for d in ("client_body", "proxy", "fastcgi", "uwsgi", "scgi"):
            os.makedirs(os.path.join(tmp, d), exist_ok=True)
        with open(os.path.join(tmp, "site.conf"), "w") as f:
            f.write(site)
        with open(os.path.join(tmp, "nginx.conf"), "w") as f:
            f.write(f"""daemon off;
worker_processes 1;
pid {tmp}/nginx.pid;
error_log {tmp}/error.log info;
{"user root;" if os.geteuid() == 0 else ""}
events {{ worker_connections 2048; }}
http {{
    access_log {tmp}/access.log;
    client_body_temp_path {tmp}/client_body;
    proxy_temp_path {tmp}/proxy;
    fastcgi_temp_path {tmp}/fastcgi;
    uwsgi_temp_path {tmp}/uwsgi;
    scgi_temp_path {tmp}/scgi;
    include {tmp}/site.conf;
}}
""")
        proxy = subprocess.Popen([nginx, "-p", tmp, "-c", os.path.join(tmp, "nginx.conf")],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        procs.append(proxy)
        for _ in range(100):
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                if proxy.poll() is not None:
                    fail("nginx exited: " + proxy.stderr.read().decode())
                time.sleep(0.05)

        if request(port, HEALTHZ)[0] != 200 or request(port, POST)[0] != 201:
            fail("/healthz or POST /v1/jobs through nginx did not succeed")
        print("nginx_front: /healthz 200 and POST /v1/jobs 201 through nginx")

        # Slow heads from one address.
        with SlowHeads("127.0.0.1", port, 200, [b"GET /healthz HTTP/1.1\r\nHost: t\r\nX-Slow: "], 0.2) as heads:
            time.sleep(0.3)
            worst = 0.0
            for _ in range(5):
                for raw, want in ((HEALTHZ, 200), (POST, 201)):
                    status, ms = request(port, raw)
                    if status != want:
                        fail(f"with 200 slow heads open, a fresh request got {status}, not {want}")
                    worst = max(worst, ms)
        slow = heads.sockets
        print(f"nginx_front: with 200 slow heads open through nginx, the slowest of 5 /healthz and 5 POSTs "
              f"took {worst:.1f} ms")

        # client_header_timeout: the slow heads, no longer sent, are closed.
        time.sleep(2.5)
        closed = 0
        for s in slow:
            s.settimeout(2)
            try:
                closed += s.recv(4096) == b""
            except (ConnectionResetError, socket.timeout):
                closed += isinstance(sys.exc_info()[1], ConnectionResetError)
            s.close()
        if closed != 200:
            fail(f"client_header_timeout closed {closed} of 200 stalled heads")
        print("nginx_front: client_header_timeout 2 s closed all 200 stalled heads")

        # limit_conn: slow bodies count, from one address.
        bodies, refused = [], 0
        head = (b"POST /v1/jobs HTTP/1.1\r\nHost: t\r\nContent-Type: application/json\r\n"
                b"Content-Length: " + str(len(JOB)).encode() + b"\r\n\r\n")
        for _ in range(60):
            s = socket.create_connection(("127.0.0.1", port), timeout=5)
            s.sendall(head + JOB[:1])
            bodies.append(s)
        time.sleep(0.5)
        for s in bodies:
            s.setblocking(False)
            try:
                data = s.recv(4096)
                refused += data.startswith(b"HTTP/1.1 429")
            except BlockingIOError:
                pass
        status, ms = request(port, HEALTHZ, source="127.0.0.2")
        for s in bodies:
            s.close()
        if refused != 60 - 32:
            fail(f"limit_conn 32: {refused} of 60 slow bodies were refused 429, expected 28")
        if status != 200:
            fail(f"another address got {status} on /healthz while one address was at its limit")
        print(f"nginx_front: limit_conn 32: 28 of 60 slow bodies from one address refused 429; "
              f"/healthz from 127.0.0.2 meanwhile 200 in {ms:.1f} ms")
    except SystemExit:
        log = os.path.join(tmp, "error.log")
        if os.path.exists(log):
            sys.stderr.write(open(log).read()[-3000:])
        raise
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
                try:
                    p.wait(timeout=15)
                except subprocess.TimeoutExpired:
                    p.kill()
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
