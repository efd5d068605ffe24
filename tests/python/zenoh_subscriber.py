#!/usr/bin/env python3
"""External zenoh client of hexskin (docs/ARCHITECTURE.md, "Bus keys and defaults"), used by scenarios/tests/zenoh_python.rs.

Listens (or connects) on a loopback endpoint as a zenoh peer with multicast and gossip scouting
off, subscribes to a key expression (default ``hexskin/**``), and prints one JSON line per sample
on stdout:

    {"key": "...", "encoding": "application/json", "bytes": 123, "payload": {...}}

``payload`` is the parsed JSON for ``application/json`` samples, else null (``error`` says why a
JSON payload did not parse). A line ``ready`` goes to stderr once the subscriber is declared.
Exits 0 after --count samples, after --idle seconds without a sample once one arrived, or at
--timeout (exit 0 without --count, 3 if fewer than --count
samples arrived). Needs ``eclipse-zenoh`` (tests/requirements.txt).
"""

import argparse
import ipaddress
import json
import queue
import sys
import time

try:
    import zenoh
except ImportError as e:  # pragma: no cover - reported to the Rust test
    print(f"zenoh_subscriber.py: cannot import zenoh ({e}); pip install -r tests/requirements.txt",
          file=sys.stderr)
    sys.exit(4)


def loopback_endpoint(ep: str) -> str:
    """Refuse anything but tcp/<loopback>:<port> (network safety)."""
    proto, sep, addr = ep.partition("/")
    if proto != "tcp" or not sep:
        raise argparse.ArgumentTypeError(f"not a tcp endpoint: {ep!r}")
    addr = addr.split("#", 1)[0].split("?", 1)[0]
    host, _, port = addr.rpartition(":")
    host = host.strip("[]")
    if not port.isdigit():
        raise argparse.ArgumentTypeError(f"bad port in {ep!r}")
    if host != "localhost":
        try:
            if not ipaddress.ip_address(host).is_loopback:
                raise ValueError
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a loopback endpoint: {ep!r}")
    return ep


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--listen", action="append", default=[], type=loopback_endpoint)
    p.add_argument("--connect", action="append", default=[], type=loopback_endpoint)
    p.add_argument("--key", default="hexskin/**")
    p.add_argument("--count", type=int, default=None)
    p.add_argument("--timeout", type=float, default=30.0)
    p.add_argument("--idle", type=float, default=None,
                   help="also exit after this many seconds without a sample, once one arrived")
    a = p.parse_args()
    if not a.listen and not a.connect:
        p.error("give --listen or --connect (a loopback endpoint)")

    config = zenoh.Config()
    config.insert_json5("mode", '"peer"')
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("scouting/gossip/enabled", "false")
    config.insert_json5("listen/endpoints", json.dumps(a.listen))
    config.insert_json5("connect/endpoints", json.dumps(a.connect))

    samples: "queue.Queue" = queue.Queue()
    session = zenoh.open(config)
    sub = session.declare_subscriber(a.key, lambda s: samples.put(s))
    print("ready", file=sys.stderr, flush=True)

    n = 0
    deadline = time.monotonic() + a.timeout
    try:
        while a.count is None or n < a.count:
            left = deadline - time.monotonic()
            if a.idle is not None and n > 0:
                left = min(left, a.idle)
            if left <= 0:
                break
            try:
                s = samples.get(timeout=left)
            except queue.Empty:
                break
            raw = s.payload.to_bytes()
            enc = str(s.encoding)
            line = {"key": str(s.key_expr), "encoding": enc, "bytes": len(raw), "payload": None}
            if enc.split(";", 1)[0] == "application/json":
                try:
                    line["payload"] = json.loads(raw)
                except ValueError as e:
                    line["error"] = f"bad JSON: {e}"
            print(json.dumps(line), flush=True)
            n += 1
    finally:
        sub.undeclare()
        session.close()
    print(f"zenoh_subscriber.py: {n} samples", file=sys.stderr, flush=True)
    if a.count is not None and n < a.count:
        return 3
    return 0


if __name__ == "__main__":
    sys.exit(main())
