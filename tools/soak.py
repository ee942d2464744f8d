#!/usr/bin/python3
"""Soak test of `yubi serve`: the demo session (six synthetic cameras) for a long run under faults.

While the service runs, a camera is unplugged or stalls every few seconds (the synthetic cameras'
repeated faults), subscribers connect and disconnect (one of them never reads), control requests
go in a loop (status, and malformed ones), and a recording is started and stopped again and again.
Every row of the table (one a minute by default) gives the service's memory (RSS), CPU (cores),
its latency p50/p99 read from the stream, the frame sets it delivered and dropped, incomplete sets,
camera faults, open file descriptors and threads. Memory must stay flat.

  /usr/bin/python3 tools/soak.py [--minutes 30] [--row-seconds 60] [--yubi build/bin/yubi]
      [--config configs/demo.yaml] [--video] [--out table.md]

Exit status 1 when the service died, or its memory grew by more than --max-growth-mb between the
second row and the last.
"""

import argparse
import json
import os
import random
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time

import zmq

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
PAGE = os.sysconf("SC_PAGE_SIZE")
TICKS = os.sysconf("SC_CLK_TCK")


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def soak_config(demo, out_dir, fault_period_s):
    """The demo config with absolute paths and repeated faults: within every period each camera is
    unplugged once (1.5 s) and stalls once (1 s), the cameras in turn, a fault every
    period / (2 × cameras) seconds."""
    demo_dir = os.path.dirname(os.path.abspath(demo))
    lines = []
    with open(demo) as f:
        text = f.read()
    names = []
    for line in text.splitlines():
        stripped = line.strip()
        if stripped.startswith("- {name:") and "backend: synthetic" in stripped:
            names.append(stripped.split("name:")[1].split(",")[0].strip())
            continue
        for key in ("rig:", "marker_set:", "model:", "subject:"):
            if stripped.startswith(key):
                indent = line[: len(line) - len(line.lstrip())]
                value = stripped[len(key):].split("#")[0].strip()
                line = f"{indent}{key} {os.path.join(demo_dir, value)}"
        lines.append(line)
    if not names:
        sys.exit(f"{demo}: no synthetic cameras (`- {{name: camN, backend: synthetic}}` lines)")
    step = fault_period_s / len(names)
    cams = []
    for i, name in enumerate(names):
        unplug = (i * step + 0.2 * step) % fault_period_s
        stall = (i * step + 0.7 * step + fault_period_s / 2) % fault_period_s
        cams.append(f"  - {{name: {name}, backend: synthetic, faults: {{unplug_at_s: {unplug:.2f}, "
                    f"unplug_for_s: 1.5, stall_at_s: {stall:.2f}, stall_for_s: 1.0, "
                    f"repeat_every_s: {fault_period_s}}}}}")
    out = []
    for line in lines:
        out.append(line)
        if line.strip() == "cameras:":
            out.extend(cams)
    path = os.path.join(out_dir, "soak.yaml")
    with open(path, "w") as f:
        f.write("\n".join(out) + "\n")
    return path, len(names)


class Proc:
    """Memory, CPU, descriptors and threads of a process, from /proc."""

    def __init__(self, pid):
        self.pid = pid
        self.last_cpu = self.cpu_s()
        self.last_t = time.monotonic()

    def cpu_s(self):
        with open(f"/proc/{self.pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / TICKS

    def rss_mb(self):
        with open(f"/proc/{self.pid}/statm") as f:
            return int(f.read().split()[1]) * PAGE / 2**20

    def fds(self):
        return len(os.listdir(f"/proc/{self.pid}/fd"))

    def threads(self):
        return len(os.listdir(f"/proc/{self.pid}/task"))

    def cores(self):
        cpu, t = self.cpu_s(), time.monotonic()
        c = (cpu - self.last_cpu) / max(t - self.last_t, 1e-6)
        self.last_cpu, self.last_t = cpu, t
        return c


class Counters:
    def __init__(self):
        self.lock = threading.Lock()
        self.latencies = []
        self.frames = 0
        self.dropped_sets = None
        self.subscriptions = 0
        self.requests = 0
        self.request_errors = 0
        self.recordings = 0
        self.status = {}

    def take_latencies(self):
        with self.lock:
            v, self.latencies = self.latencies, []
            n, self.frames = self.frames, 0
        return v, n


def watcher(ctx, pub, c, stop):
    """Reads every frame: latency and the service's dropped-set count."""
    sub = ctx.socket(zmq.SUB)
    sub.setsockopt(zmq.RCVTIMEO, 200)
    sub.setsockopt(zmq.SUBSCRIBE, b"")
    sub.connect(pub)
    while not stop.is_set():
        try:
            topic, body = sub.recv_multipart()
        except zmq.Again:
            continue
        msg = json.loads(body)
        with c.lock:
            if topic == b"frame":
                c.latencies.append(msg["latency_us"])
                c.frames += 1
                c.dropped_sets = msg.get("dropped_sets", c.dropped_sets)
            else:
                c.status = msg
    sub.close(linger=0)


def churn(ctx, pub, c, stop, rng):
    """Subscribers that come and go, and one that connects now and then and never reads."""
    while not stop.is_set():
        sub = ctx.socket(zmq.SUB)
        sub.setsockopt(zmq.RCVTIMEO, 100)
        sub.setsockopt(zmq.SUBSCRIBE, rng.choice([b"frame", b"status", b""]))
        sub.connect(pub)
        with c.lock:
            c.subscriptions += 1
        reads = rng.random() > 0.2
        end = time.monotonic() + rng.uniform(0.3, 4.0)
        while time.monotonic() < end and not stop.is_set():
            if reads:
                try:
                    sub.recv_multipart()
                except zmq.Again:
                    pass
            else:
                time.sleep(0.1)
        sub.close(linger=0)


def control(ctx, ctl, c, stop, rng, rec_root, video, record_every_s, record_for_s):
    """Status requests in a loop, malformed requests, and recordings started and stopped."""
    req = None

    def ask(payload):
        nonlocal req
        if req is None:
            req = ctx.socket(zmq.REQ)
            req.setsockopt(zmq.RCVTIMEO, 10000)
            req.setsockopt(zmq.SNDTIMEO, 2000)
            req.setsockopt(zmq.LINGER, 0)
            req.connect(ctl)
        req.send(payload)
        try:
            reply = json.loads(req.recv())
        except zmq.Again:
            req.close(linger=0)
            req = None
            with c.lock:
                c.request_errors += 1
            return None
        with c.lock:
            c.requests += 1
        return reply

    next_record = time.monotonic() + record_every_s / 2
    recording = None
    n = 0
    while not stop.is_set():
        now = time.monotonic()
        if recording is None and now >= next_record:
            n += 1
            recording = os.path.join(rec_root, f"rec{n}")
            r = ask(json.dumps({"cmd": "record-start", "dir": recording, "video": video}).encode())
            if not r or not r.get("ok"):
                print(f"soak: record-start failed: {r}", file=sys.stderr)
                recording = None
            stop_at = now + record_for_s
            next_record = now + record_every_s
        elif recording is not None and now >= stop_at:
            r = ask(b'{"cmd": "record-stop"}')
            if r and r.get("ok"):
                with c.lock:
                    c.recordings += 1
            else:
                print(f"soak: record-stop failed: {r}", file=sys.stderr)
            shutil.rmtree(recording, ignore_errors=True)  # disk stays flat too
            recording = None
        roll = rng.random()
        if roll < 0.05:
            ask(b"\xff\xfe\x00" * 40)
        elif roll < 0.10:
            ask(b'{"cmd": "no-such-command"}')
        else:
            ask(b'{"cmd": "status"}')
        time.sleep(0.2)
    if recording is not None:
        ask(b'{"cmd": "record-stop"}')
        shutil.rmtree(recording, ignore_errors=True)
    if req is not None:
        req.close(linger=0)


def percentile(v, q):
    if not v:
        return float("nan")
    v = sorted(v)
    return v[min(len(v) - 1, int(len(v) * q))]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--minutes", type=float, default=30)
    ap.add_argument("--row-seconds", type=float, default=60)
    ap.add_argument("--yubi", default=os.path.join(ROOT, "build", "bin", "yubi"))
    ap.add_argument("--config", default=os.path.join(ROOT, "configs", "demo.yaml"))
    ap.add_argument("--fault-period-s", type=float, default=30,
                    help="each camera is unplugged once and stalls once in every period")
    ap.add_argument("--record-every-s", type=float, default=40)
    ap.add_argument("--record-for-s", type=float, default=15)
    ap.add_argument("--video", action="store_true", help="recordings with video")
    ap.add_argument("--max-growth-mb", type=float, default=8)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", help="also write the table to this file")
    args = ap.parse_args()

    work = tempfile.mkdtemp(prefix="yubi-soak-")
    cfg, n_cams = soak_config(args.config, work, args.fault_period_s)
    pub = f"tcp://127.0.0.1:{free_port()}"
    ctl = f"tcp://127.0.0.1:{free_port()}"
    cmd = [args.yubi, "serve", "--http", "off", "--config", cfg, "--pub", pub, "--ctl", ctl]
    if args.video:
        cmd.append("--record-video")
    log = open(os.path.join(work, "serve.log"), "w")
    serve = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)
    proc = Proc(serve.pid)
    ctx = zmq.Context()
    c = Counters()
    stop = threading.Event()
    rng = random.Random(args.seed)
    rec_root = os.path.join(work, "recordings")
    os.makedirs(rec_root)
    threads = [
        threading.Thread(target=watcher, args=(ctx, pub, c, stop)),
        threading.Thread(target=churn, args=(ctx, pub, c, stop, random.Random(rng.random()))),
        threading.Thread(target=churn, args=(ctx, pub, c, stop, random.Random(rng.random()))),
        threading.Thread(target=control, args=(ctx, ctl, c, stop, random.Random(rng.random()),
                                               rec_root, args.video, args.record_every_s,
                                               args.record_for_s)),
    ]
    for t in threads:
        t.start()

    header = ("| min | RSS MB | CPU cores | sets/s | latency p50 ms | p99 ms | dropped sets | "
              "incomplete sets | cameras lost | subs | requests | recordings | fds | threads |")
    rows = [header, "|" + "---|" * (header.count("|") - 1)]
    print(f"soak: {' '.join(cmd)}\nsoak: {n_cams} cameras, faults every "
          f"{args.fault_period_s / n_cams / 2:.1f} s, {args.minutes} min", file=sys.stderr)
    print("\n".join(rows), flush=True)
    start = time.monotonic()
    last_dropped = last_incomplete = last_faults = 0
    last_subs = last_requests = last_recordings = 0
    rss = []
    died = False
    try:
        row = 0
        while time.monotonic() - start < args.minutes * 60:
            row += 1
            end = start + row * args.row_seconds
            while time.monotonic() < end:
                if serve.poll() is not None:
                    died = True
                    break
                time.sleep(0.5)
            if died:
                break
            lat, frames = c.take_latencies()
            with c.lock:
                st = c.status
                dropped = c.dropped_sets or 0
                subs, requests, recs = c.subscriptions, c.requests, c.recordings
            pipe = st.get("pipeline", {})
            incomplete = pipe.get("incomplete_sets", 0)
            faults = sum(cam.get("lost", 0) for cam in st.get("cameras", {}).values())
            mb = proc.rss_mb()
            rss.append(mb)
            line = (f"| {row * args.row_seconds / 60:.1f} | {mb:.1f} | {proc.cores():.2f} | "
                    f"{frames / args.row_seconds:.1f} | {percentile(lat, 0.5) / 1000:.2f} | "
                    f"{percentile(lat, 0.99) / 1000:.2f} | {dropped - last_dropped} | "
                    f"{incomplete - last_incomplete} | {faults - last_faults} | "
                    f"{subs - last_subs} | {requests - last_requests} | {recs - last_recordings} | "
                    f"{proc.fds()} | {proc.threads()} |")
            last_dropped, last_incomplete, last_faults = dropped, incomplete, faults
            last_subs, last_requests, last_recordings = subs, requests, recs
            rows.append(line)
            print(line, flush=True)
    finally:
        stop.set()
        for t in threads:
            t.join()
        if serve.poll() is None:
            serve.send_signal(signal.SIGINT)
            try:
                serve.wait(30)
            except subprocess.TimeoutExpired:
                serve.kill()
        ctx.term()
        log.close()
    growth = rss[-1] - rss[1] if len(rss) > 2 else 0.0
    verdict = (f"RSS {rss[1]:.1f} → {rss[-1]:.1f} MB from row 2 to the last ({growth:+.1f} MB)"
               if len(rss) > 2 else "too short to judge memory")
    print(f"\n{verdict}; service exit {serve.returncode}; log {log.name}", flush=True)
    if args.out:
        with open(args.out, "w") as f:
            f.write("\n".join(rows) + f"\n\n{verdict}\n")
    if died:
        print("soak: the service died", file=sys.stderr)
        return 1
    if growth > args.max_growth_mb:
        print(f"soak: memory grew by {growth:.1f} MB", file=sys.stderr)
        return 1
    shutil.rmtree(rec_root, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
