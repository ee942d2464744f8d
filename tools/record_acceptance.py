#!/usr/bin/python3
"""Recording that keeps every frame: the live service with recording off and on, crashes of a
recording service at random moments, and replay from the marker regions.

  record_acceptance.py --yubi build/bin/yubi --config configs/demo.yaml --fps 240 --seconds 60 \
      --kills 10 --work WORKDIR

Prints, for each part, what it measured and whether it held:
  live      latency p50/p99, incomplete and dropped sets, camera frames, with recording off and on
            (rows and marker regions; then with video too): sets, rows, regions written, bytes/s,
            the video's kept rate
  kill      `kill -9` of a recording service at random moments: the seconds lost before the kill,
            then `yubi track` and `yubi serve --source` reading what is left
  replay    `yubi serve --source --from-regions --fast` re-recording the observations: identical
            blobs.csv, and frame sets per second; `yubi track --from-regions` sets per second
"""
import argparse
import json
import os
import random
import re
import shutil
import signal
import struct
import subprocess
import sys
import time

import zmq

PUB, CTL = 17830, 17831


def derived_config(src, fps, work, extra="", prerender=0):
    """The config with paths made absolute and the rate set (and the synthetic cameras' frames
    rendered before the start, so that the cameras' simulation is not what is measured)."""
    base = os.path.dirname(os.path.abspath(src))
    text = open(src).read()

    def absolute(m):
        key, value = m.group(1), m.group(2).strip()
        if value.startswith("/"):
            return m.group(0)
        return "%s: %s" % (key, os.path.join(base, value))

    text = re.sub(r"^(\s*(?:rig|marker_set|model|subject)): *([^#\n{]+)", absolute, text,
                  flags=re.M)
    text = re.sub(r"^fps: *[0-9.]+", "fps: %g" % fps, text, flags=re.M)
    if prerender:
        text = re.sub(r"^synthetic:\n", "synthetic:\n  prerender: %d\n" % prerender, text,
                      flags=re.M)
    path = os.path.join(work, "config.yaml")
    with open(path, "w") as f:
        f.write(text + extra)
    return path


def ctl(cmd, timeout_ms=3000):
    ctx = zmq.Context.instance()
    s = ctx.socket(zmq.REQ)
    s.setsockopt(zmq.LINGER, 0)
    s.setsockopt(zmq.RCVTIMEO, timeout_ms)
    s.connect("tcp://127.0.0.1:%d" % CTL)
    try:
        s.send_string(json.dumps(cmd))
        return json.loads(s.recv_string())
    except zmq.error.Again:
        return None
    finally:
        s.close()


def serve(yubi, config, args):
    cmd = [yubi, "serve", "--http", "off",
           "--config", config, "--quiet", "--pub", "tcp://127.0.0.1:%d" % PUB,
           "--ctl", "tcp://127.0.0.1:%d" % CTL] + args
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def wait_status(timeout=30):
    end = time.time() + timeout
    while time.time() < end:
        s = ctl({"cmd": "status"}, 1000)
        if s and s.get("ok"):
            return s
        time.sleep(0.2)
    return None


def rows(rec):
    """frames.csv: sets, ok rows, the last timestamp (ns)."""
    sets, ok, last_ts = set(), 0, 0
    with open(os.path.join(rec, "frames.csv")) as f:
        next(f, None)
        for line in f:
            p = line.rstrip("\n").split(",")
            if len(p) < 5:
                continue
            sets.add(int(p[0]))
            ok += p[3] == "ok"
            last_ts = max(last_ts, int(p[2]))
    return len(sets), ok, last_ts


def region_records(path):
    """Records of a cam<N>.regions file (zstd frames after a 24-byte header), whole ones only."""
    with open(path, "rb") as f:
        f.seek(24)
        data = subprocess.run(["zstd", "-dcq"], stdin=f, capture_output=True).stdout
    n, at = 0, 0
    while at + 24 <= len(data):
        boxes = struct.unpack_from("<I", data, at + 20)[0]
        head = 24 + 8 * boxes
        if at + head > len(data):
            break
        pixels = sum(struct.unpack_from("<H", data, at + 24 + 8 * i + 4)[0] *
                     struct.unpack_from("<H", data, at + 24 + 8 * i + 6)[0] for i in range(boxes))
        if at + head + pixels > len(data):
            break
        at += head + pixels
        n += 1
    return n


def load():
    """The machine's load average over the last minute (other processes share the cores)."""
    return "load %.1f" % os.getloadavg()[0]


def du(path):
    return sum(os.path.getsize(os.path.join(d, f)) for d, _, fs in os.walk(path) for f in fs)


def live_run(a, config, label, record_args, rec):
    p = serve(a.yubi, config, record_args)
    if not wait_status():
        p.kill()
        sys.exit("%s: the service did not answer: %s" % (label, p.communicate()[0]))
    samples = []
    t0 = time.time()
    while time.time() - t0 < a.seconds:
        time.sleep(min(5, a.seconds - (time.time() - t0)) if a.seconds > 0 else 0)
        s = ctl({"cmd": "status"})
        if s:
            samples.append(s)
    final = samples[-1]
    stop = ctl({"cmd": "record-stop"}) if rec else None
    ctl({"cmd": "shutdown"})
    out = p.communicate(timeout=120)[0]
    pl = final["pipeline"]
    cams = final["cameras"]
    frames = sum(c["frames"] for c in cams.values())
    p50 = sorted(s["pipeline"]["latency_us"]["p50"] for s in samples)[len(samples) // 2]
    p99 = max(s["pipeline"]["latency_us"]["p99"] for s in samples)
    line = ("%-22s sets %d, camera frames %d, latency p50 %d us, p99 (worst 4096-set window) %d us,"
            " incomplete sets %d, dropped sets %d, late %d; %s" %
            (label, pl["frames"], frames, p50, p99, pl["incomplete_sets"], pl["dropped_sets"],
             pl["late"], load()))
    print(line)
    if rec:
        sets, ok, _ = rows(rec)
        info = open(os.path.join(rec, "session.yaml")).read()
        regions = [region_records(os.path.join(rec, f)) for f in sorted(os.listdir(rec))
                   if f.endswith(".regions")]
        size = du(rec)
        m = re.search(r"video_every: (\d+)", info)
        print("%-22s written: %d sets, %d ok rows, %d region records (%s), lost %d; %.2f MB/s on "
              "disk (%.1f MB)%s" %
              ("", sets, ok, sum(regions), "= ok rows" if sum(regions) == ok else "MISMATCH",
               ok - sum(regions), size / a.seconds / 1e6, size / 1e6,
               ("; video keeps every %s frame (%.1f Hz)" % (m.group(1), a.fps / int(m.group(1))))
               if m else ""))
        if stop:
            print("%-22s record-stop: %s" % ("", stop.get("summary", stop)))
    return out


def kill_runs(a, config, work):
    print("\nkill -9 at %d random moments (%g Hz):" % (a.kills, a.fps))
    worst, bad = 0.0, 0
    rng = random.Random(a.seed)
    for i in range(a.kills):
        rec = os.path.join(work, "kill%d" % i)
        shutil.rmtree(rec, ignore_errors=True)
        p = serve(a.yubi, config, ["--record", rec])
        if not wait_status():
            p.kill()
            sys.exit("kill %d: the service did not answer: %s" % (i, p.communicate()[0]))
        started = time.time()
        time.sleep(rng.uniform(1.5, 6.0))
        # The frame sets the service had published (and handed to the recorder) just before.
        status = ctl({"cmd": "status"}, 1000)
        os.kill(p.pid, signal.SIGKILL)
        killed = time.time()
        elapsed = killed - started
        p.communicate()
        published = status["pipeline"]["frames"] if status else 0
        sets, ok, _ = rows(rec)
        # The rows' last flush: what came after it is what a crash loses.
        flushed = killed - os.path.getmtime(os.path.join(rec, "frames.csv"))
        regions = sum(region_records(os.path.join(rec, f)) for f in os.listdir(rec)
                      if f.endswith(".regions"))
        # Seconds of the sets that did not reach the disk, at the rate the sets came.
        rate = published / elapsed if elapsed > 0 else 0
        lost_s = max(0, published - sets) / rate if rate > 0 else 0.0
        worst = max(worst, lost_s)
        t = subprocess.run([a.yubi, "track", "--recording", rec, "--allow-incomplete", "--out",
                            os.path.join(work, "kill%d.csv" % i)], capture_output=True, text=True)
        tracked = 0
        if t.returncode == 0:
            with open(os.path.join(work, "kill%d.csv" % i)) as f:
                tracked = len({line.split(",")[0] for line in f.readlines()[1:]})
        again = rec + "_replay"
        shutil.rmtree(again, ignore_errors=True)
        s = subprocess.run([a.yubi, "serve", "--http", "off",
                            "--source", rec, "--allow-incomplete", "--fast",
                            "--quiet", "--pub", "tcp://127.0.0.1:%d" % PUB, "--ctl",
                            "tcp://127.0.0.1:%d" % CTL, "--record", again],
                           capture_output=True, text=True)
        replayed = rows(again)[0] if s.returncode == 0 and os.path.exists(again) else -1
        held = lost_s <= 1.0 and flushed <= 1.0 and t.returncode == 0 and s.returncode == 0
        bad += not held
        print("  kill %d after %.1f s: %d sets published, %d sets, %d ok rows, %d region records on "
              "disk: %.2f s of sets lost, last flush %.2f s before the kill; track %s (%d frames with markers); serve --source %s, %d sets "
              "replayed%s" %
              (i, elapsed, published, sets, ok, regions, lost_s, flushed,
               "ok" if t.returncode == 0 else "FAILED " + t.stderr, tracked,
               "ok" if s.returncode == 0 else "FAILED " + s.stderr[-300:], replayed,
               "" if held else "  <-- did not hold"))
        shutil.rmtree(again, ignore_errors=True)
    print("  worst loss %.2f s of sets; %d of %d runs held; %s" % (worst, a.kills - bad, a.kills,
                                                                  load()))


def replay(a, work, rec):
    print("\nreplay from the marker regions of %s:" % rec)
    again = os.path.join(work, "replay")
    shutil.rmtree(again, ignore_errors=True)
    sets = rows(rec)[0]
    for pace in [[], ["--fast"]]:
        shutil.rmtree(again, ignore_errors=True)
        t0 = time.time()
        s = subprocess.run([a.yubi, "serve", "--http", "off",
                            "--source", rec, "--from-regions", "--quiet", "--pub",
                            "tcp://127.0.0.1:%d" % PUB, "--ctl", "tcp://127.0.0.1:%d" % CTL,
                            "--record", again] + pace, capture_output=True, text=True)
        dt = time.time() - t0
        same = (s.returncode == 0 and open(os.path.join(again, "blobs.csv")).read() ==
                open(os.path.join(rec, "blobs.csv")).read())
        print("  serve --source --from-regions %s: %d sets in %.1f s = %.0f sets/s (with start-up,"
              " labelling and re-recording); %d sets re-recorded; blobs.csv %s the live one; %s" %
              (" ".join(pace) or "(paced)", sets, dt, sets / dt, rows(again)[0],
               "identical to" if same else "DIFFERENT from", load()))
        if s.returncode:
            print(s.stdout, s.stderr)
    for flag in ["--from-regions", "--from-blobs"]:
        t0 = time.time()
        t = subprocess.run([a.yubi, "track", "--recording", rec, flag, "--out",
                            os.path.join(work, "track%s.csv" % flag)], capture_output=True,
                           text=True)
        dt = time.time() - t0
        print("  track %s: %d sets in %.1f s = %.0f sets/s%s; %s" %
              (flag, sets, dt, sets / dt, "" if t.returncode == 0 else " FAILED " + t.stderr,
               load()))
    a_ = open(os.path.join(work, "track--from-regions.csv")).read()
    b_ = open(os.path.join(work, "track--from-blobs.csv")).read()
    print("  track's markers from regions %s those from the observations" %
          ("identical to" if a_ == b_ else "DIFFERENT from"))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--yubi", required=True)
    ap.add_argument("--config", required=True)
    ap.add_argument("--work", required=True,
                    help="folder for the recordings (emptied when the live part runs)")
    ap.add_argument("--fps", type=float, default=240)
    ap.add_argument("--seconds", type=float, default=60)
    ap.add_argument("--kills", type=int, default=10)
    ap.add_argument("--kill-fps", type=float, default=0, help="rate of the kill runs (default --fps)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--prerender", type=int, default=0,
                    help="synthetic cameras: frames rendered before the start and cycled (0: live)")
    ap.add_argument("--parts", default="live,kill,replay")
    a = ap.parse_args()
    a.yubi = os.path.abspath(a.yubi)
    parts = a.parts.split(",")
    if "live" in parts:
        shutil.rmtree(a.work, ignore_errors=True)
    os.makedirs(a.work, exist_ok=True)
    config = derived_config(a.config, a.fps, a.work, prerender=a.prerender)
    rec = os.path.join(a.work, "on")
    if "live" in parts:
        print("live: %s at %g Hz for %g s" % (a.config, a.fps, a.seconds))
        live_run(a, config, "recording off", [], None)
        live_run(a, config, "recording on", ["--record", rec], rec)
        video = os.path.join(a.work, "on_video")
        live_run(a, config, "recording on, video", ["--record", video, "--record-video"], video)
    if "kill" in parts:
        kill_config = config if not a.kill_fps else derived_config(a.config, a.kill_fps, a.work,
                                                                   prerender=a.prerender)
        kill_runs(a, kill_config, a.work)
    if "replay" in parts and os.path.exists(rec):
        replay(a, a.work, rec)


if __name__ == "__main__":
    main()
