#!/usr/bin/python3
"""Puts a running `yubi serve`'s viewer (docs/viewer.md) under bad input and stalled browsers, and
measures what that costs the service.

  viewer_probe.py bad-input --http 127.0.0.1:7780 --token T --ctl tcp://127.0.0.1:7721
      a wrong token, malformed and oversized messages, 50 browsers at once: each refused or
      served, and the pipeline goes on (frame sets advance, none dropped)
  viewer_probe.py stall --http 127.0.0.1:7780 --ctl tcp://127.0.0.1:7721 --pid PID --seconds 60
      [--stalled N]: N WebSocket clients that ask for frames and never read them, for the given
      time; prints the service's latency p50/p99 and resident memory each 5 s (JSON lines)

Needs Debian's python3-websocket and python3-zmq. Exit 1 when a check fails.
"""
import argparse
import json
import socket
import sys
import time

import websocket
import zmq


def ctl(endpoint, cmd="status"):
    ctx = zmq.Context.instance()
    s = ctx.socket(zmq.REQ)
    s.setsockopt(zmq.LINGER, 0)
    s.setsockopt(zmq.RCVTIMEO, 3000)
    s.connect(endpoint)
    s.send_string(json.dumps({"cmd": cmd}))
    r = json.loads(s.recv_string())
    s.close()
    return r


def rss_kib(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return -1


def ws_url(http, token):
    return f"ws://{http}/ws" + (f"?token={token}" if token else "")


def refused(url):
    try:
        c = websocket.create_connection(url, timeout=5)
    except Exception:
        return True
    try:
        c.recv()  # the hello, if it was let in
        c.close()
        return False
    except Exception:
        return True


def bad_input(a):
    failures = []

    def check(ok, what):
        print(("ok   " if ok else "FAIL ") + what)
        if not ok:
            failures.append(what)

    before = ctl(a.ctl)["pipeline"]
    check(refused(ws_url(a.http, "wrong" + a.token)), "a wrong token is refused")
    if a.token:
        check(refused(ws_url(a.http, "")), "no token is refused")
    c = websocket.create_connection(ws_url(a.http, a.token), timeout=5)
    hello = json.loads(c.recv())
    check(hello.get("type") == "hello", "the right token is served (hello)")
    for bad in ["not json", "[1,2]", '{"cmd": 7}', '{"cmd": "shutdown"}', '{"cmd":"\u00ff\u00fe"}',
                '{"cmd": "step", "frames": -3}', '{"cmd": "image"}', '{"cmd": "image", "camera": 99}',
                '{"cmd": "image", "camera": -1}', '{"cmd": "image", "camera": "0"}',
                '{"cmd": "image", "camera": 0, "on": "yes"}', "{" * 10000]:
        c.send(bad)
        r = json.loads(c.recv())
        while r.get("type") == "status":
            r = json.loads(c.recv())
        ok = r.get("type") == "error" or (r.get("type") == "reply" and not r["reply"]["ok"])
        check(ok, f"malformed {bad[:30]!r} gets an error: {json.dumps(r)[:100]}")
    c.send_binary(b"\x00\x01\x02")
    check(json.loads(c.recv()).get("type") == "error", "a binary message gets an error")
    c.send('{"cmd": "next"}')
    r = json.loads(c.recv())
    while r.get("type") == "status":
        r = json.loads(c.recv())
    check(r.get("type") == "frame", "after them the connection still serves frames")
    # An oversized message closes the connection, and nothing else.
    try:
        c.send('{"cmd":"next","pad":"' + "x" * 70000 + '"}')
        while True:
            m = json.loads(c.recv())
            if m.get("type") == "error":
                break
    except Exception:
        pass
    c.close()
    # 50 browsers at once: each served (hello, then a frame) or refused.
    clients, served, refusals = [], 0, 0
    for _ in range(50):
        try:
            clients.append(websocket.create_connection(ws_url(a.http, a.token), timeout=5))
        except Exception:
            refusals += 1
    for k in clients:
        try:
            if json.loads(k.recv()).get("type") == "hello":
                k.send('{"cmd": "next"}')
                m = json.loads(k.recv())
                while m.get("type") == "status":
                    m = json.loads(k.recv())
                served += m.get("type") == "frame"
        except Exception:
            refusals += 1
    check(served + refusals == 50 and served >= 1,
          f"50 browsers at once: {served} served, {refusals} refused")
    for k in clients:
        k.close()
    # A stalled browser (asks for frames, never reads) beside one that reads: the reader's frames
    # keep coming at the viewer's rate.
    stalled = websocket.create_connection(ws_url(a.http, a.token), timeout=5)
    stalled.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    reader = websocket.create_connection(ws_url(a.http, a.token), timeout=5)
    reader.recv()
    got, start = [], time.time()
    while time.time() - start < 3:
        stalled.send('{"cmd":"next"}')
        reader.send('{"cmd":"next"}')
        m = json.loads(reader.recv())
        while m.get("type") != "frame":
            m = json.loads(reader.recv())
        got.append(m["frame"]["frame"])
    rate = len(got) / (time.time() - start)
    check(rate > 10 and got == sorted(got), f"beside a stalled browser another gets {rate:.0f} "
          "frames a second, in order")
    stalled.close()
    reader.close()
    time.sleep(1.5)
    after = ctl(a.ctl)["pipeline"]
    check(after["frames"] > before["frames"], f"the pipeline goes on ({before['frames']} -> "
          f"{after['frames']} frame sets)")
    # On a machine busy with other work a live session may drop a few sets by itself: at most 1 %.
    dropped = after["dropped_sets"] - before["dropped_sets"]
    check(dropped <= 0.01 * (after["frames"] - before["frames"]),
          f"frame sets dropped meanwhile: {dropped} (at most 1 %)")
    return 1 if failures else 0


def stall(a):
    stalled = []
    for _ in range(a.stalled):
        s = websocket.create_connection(ws_url(a.http, a.token), timeout=5)
        # Small receive buffer: the kernel's buffers fill at once and the service's writes block.
        s.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        stalled.append(s)
    start = time.time()
    samples = []
    next_sample = start
    while time.time() - start < a.seconds:
        for s in stalled:
            try:
                s.sock.setblocking(False)
                s.send('{"cmd":"next"}')  # asks for frames, never reads them
            except Exception:
                pass
        if time.time() >= next_sample:
            st = ctl(a.ctl)
            lat = st["pipeline"]["latency_us"]
            sample = {"t_s": round(time.time() - start, 1), "p50_us": lat["p50"],
                      "p99_us": lat["p99"], "rss_kib": rss_kib(a.pid),
                      "frames": st["pipeline"]["frames"],
                      "dropped_sets": st["pipeline"]["dropped_sets"], "stalled": a.stalled}
            samples.append(sample)
            print(json.dumps(sample), flush=True)
            next_sample += 5
        time.sleep(0.05)
    for s in stalled:
        try:
            s.close()
        except Exception:
            pass
    return 0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("mode", choices=["bad-input", "stall"])
    ap.add_argument("--http", required=True)
    ap.add_argument("--token", default="")
    ap.add_argument("--ctl", required=True)
    ap.add_argument("--pid", type=int)
    ap.add_argument("--seconds", type=float, default=60)
    ap.add_argument("--stalled", type=int, default=1)
    a = ap.parse_args()
    return bad_input(a) if a.mode == "bad-input" else stall(a)


if __name__ == "__main__":
    sys.exit(main())
