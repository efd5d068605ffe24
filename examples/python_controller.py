#!/usr/bin/env python3
"""A controller of your own, in Python, for a hexskin world in another process.

Start the world, then this controller (in either order):

    hexskin run scenarios/configs/hrp2_touch.toml --serve-robot --listen tcp/127.0.0.1:7447
    python3 examples/python_controller.py --connect tcp/127.0.0.1:7447 --ticks 400

Each control tick is one zenoh query on hexskin/<robot>/robot/exchange: the payload is a
RobotCommand (JSON), the reply the RobotInput of that tick -- the skin samples and tactile
events the host decoded by cell ID, the joint encoders, the force sensors the robot has
(docs/ARCHITECTURE.md, "The robot/world boundary"). Nothing of the world's state arrives.

This one is a reflex: it swings the first joint slowly and reverses whenever a cell feels
more than --threshold newtons. It prints one JSON line with what it saw.
Needs the PyPI package eclipse-zenoh (tests/requirements.txt).
"""

import argparse
import json
import sys
import time

import zenoh


def ask(session, key, value, timeout_s):
    """One query with a JSON payload; the decoded reply, or an exception with the world's error."""
    payload = None if value is None else json.dumps(value).encode()
    replies = session.get(
        key,
        payload=payload,
        encoding=zenoh.Encoding.APPLICATION_JSON,
        timeout=timeout_s,
        consolidation=zenoh.ConsolidationMode.NONE,
        express=True,
    )
    for reply in replies:
        if reply.ok is not None:
            return json.loads(reply.ok.payload.to_bytes())
        raise RuntimeError(reply.err.payload.to_bytes().decode(errors="replace"))
    return None


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--connect", default="tcp/127.0.0.1:7447")
    p.add_argument("--robot", default="hrp2-upper")
    p.add_argument("--ticks", type=int, default=400)
    p.add_argument("--speed", type=float, default=0.2, help="rad/s of the first joint")
    p.add_argument("--threshold", type=float, default=0.5, help="N on one cell")
    p.add_argument("--timeout", type=float, default=20.0, help="s to wait for the world")
    args = p.parse_args()

    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("scouting/gossip/enabled", "false")
    conf.insert_json5("listen/endpoints", "[]")
    conf.insert_json5("connect/endpoints", json.dumps([args.connect]))
    prefix = f"hexskin/{args.robot}/robot"
    with zenoh.open(conf) as session:
        # the handshake: ask until a world answers
        deadline = time.monotonic() + args.timeout
        info = None
        while info is None:
            asked = time.monotonic()
            info = ask(session, f"{prefix}/start", "scene", 1.0)
            if info is None and time.monotonic() > deadline:
                print(f"no world answered on {prefix}/start", file=sys.stderr)
                return 1
            if info is None:  # nobody there yet: try again in a second, do not spin
                time.sleep(max(0.0, 1.0 - (time.monotonic() - asked)))
        dof = info["dof"]
        direction, reversals, samples, events, max_force = 1.0, 0, 0, 0, 0.0
        q = None
        for tick in range(args.ticks):
            v = [0.0] * dof
            v[0] = direction * args.speed
            cmd = {"tick": tick, "target": {"VelocityRadS": v}, "operator": None}
            inp = ask(session, f"{prefix}/exchange", cmd, args.timeout)
            if inp is None:
                print(f"the world did not answer tick {tick}", file=sys.stderr)
                return 1
            samples += len(inp["skin"]["samples"])
            events += len(inp["skin"]["events"])
            felt = max((sum(s["force_n"]) for s in inp["skin"]["samples"]), default=0.0)
            max_force = max(max_force, felt)
            if felt > args.threshold:
                direction, reversals = -direction, reversals + 1
            q = inp["encoders"]["q_rad"]
        served = ask(session, f"{prefix}/end", None, args.timeout)
    print(json.dumps({
        "robot": info["robot"], "dof": dof, "tick_ns": info["tick_ns"], "ticks": args.ticks,
        "samples": samples, "events": events, "max_cell_force_n": max_force,
        "reversals": reversals, "q0_rad": q[0] if q else None, "served": served,
    }))
    return 0


if __name__ == "__main__":
    sys.exit(main())
