"""Slow clients: connections that send a request head and then one byte
every `interval` seconds, never finishing it (tests/nginx_front.py,
bench/slow_clients.py).

    with SlowHeads(host, port, n, heads, interval) as slow:
        ...          # slow.sockets trickle meanwhile
    # the trickle has stopped; the sockets are still open for the caller
"""
import socket
import threading


class SlowHeads:
    def __init__(self, host, port, n, heads, interval):
        self.sockets = []
        for i in range(n):
            s = socket.create_connection((host, port), timeout=5)
            s.sendall(heads[i % len(heads)])
            self.sockets.append(s)
        self._interval = interval
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._trickle, daemon=True)

    def _trickle(self):
        while not self._stop.is_set():
            for s in self.sockets:
                try:
                    s.send(b"a")
                except OSError:
                    pass
            self._stop.wait(self._interval)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()
        return False
