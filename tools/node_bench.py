#!/usr/bin/env python3
"""Measures a session on camera nodes: N synthetic cameras (pre-rendered) over K `yubi node`
processes, and `yubi serve` assembling their frame sets, on this computer (docs/benchmarks.md).

For each camera count it writes a rig of that many cameras (the demo rig's six, again and again,
each copy turned about the vertical), K node configs and the session's, runs them for --seconds
after --warmup, and prints a table row from the session's status: frame sets a second, sets not
published (of the cameras' rate), sets published incomplete, latency from the last node message
to publish (p50, p99), the nodes' own grab-to-send latency and link delay, bytes on the wire per
frame set and per camera frame, and the CPU each process took.

    /usr/bin/python3 tools/node_bench.py                      # 6, 12, 24 cameras, 4 nodes, 240 Hz
    /usr/bin/python3 tools/node_bench.py --cameras 24 --nodes 4 --fps 240 --scale 0.5
"""
import argparse
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
YUBI = os.path.join(ROOT, "build", "bin", "yubi")


def rig_text(n, scale):
    """The demo rig's cameras repeated to n, copy k turned 360k/ceil(n/6)/6 degrees about Y."""
    text = open(os.path.join(ROOT, "configs", "demo_rig.yaml")).read()
    blocks = re.split(r"\n  - name: ", text.split("cameras:\n", 1)[1])
    blocks = [b if b.startswith("name: ") else "name: " + b for b in
              [b[len("  - "):] if b.startswith("  - ") else b for b in blocks]]
    cams = []
    for b in blocks:
        name = re.search(r"name: (\S+)", b).group(1)
        w = int(re.search(r"width: (\d+)", b).group(1))
        h = int(re.search(r"height: (\d+)", b).group(1))
        k = [float(x) for x in re.search(r"camera_matrix: \[([^\]]+)\]", b).group(1).split(",")]
        d = re.search(r"dist_coeffs: \[([^\]]+)\]", b).group(1)
        r = [float(x) for x in re.search(r"rotation_matrix: \[([^\]]+)\]", b).group(1).split(",")]
        t = re.search(r"translation: \[([^\]]+)\]", b).group(1)
        cams.append((name, w, h, k, d, r, t))
    copies = math.ceil(n / len(cams))
    out = ["format: yubi.rig/1", "cameras:"]
    for i in range(n):
        name, w, h, k, d, r, t = cams[i % len(cams)]
        a = 2 * math.pi * (i // len(cams)) / copies / len(cams)
        c, s = math.cos(a), math.sin(a)
        # cam_from_world · world_from_turned: R' = R · Ry(-a) (the volume turns under the camera).
        ry = [c, 0, s, 0, 1, 0, -s, 0, c]
        rr = [sum(r[3 * i2 + m] * ry[3 * m + j] for m in range(3)) for i2 in range(3) for j in range(3)]
        ks = [k[0] * scale, k[1] * scale, (k[2] + 0.5) * scale - 0.5, (k[3] + 0.5) * scale - 0.5]
        out += [f"  - name: cam{i}",
                f"    width: {int(w * scale)}",
                f"    height: {int(h * scale)}",
                f"    camera_matrix: [{', '.join(f'{x:.6f}' for x in ks)}]",
                f"    dist_coeffs: [{d}]",
                "    cam_from_world:",
                f"      rotation_matrix: [{', '.join(f'{x:.15f}' for x in rr)}]",
                f"      translation: [{t}]"]
    return "\n".join(out) + "\n"


def cpu_seconds(pid):
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except OSError:
        return 0.0


def status(ctl):
    out = subprocess.run([YUBI, "ctl", "--endpoint", ctl, "status"], capture_output=True,
                         text=True, timeout=10)
    return json.loads(out.stdout)


def run(n, nodes, fps, seconds, warmup, scale, prerender, port):
    d = tempfile.mkdtemp(prefix="yubi_node_bench_")
    try:
        open(os.path.join(d, "rig.yaml"), "w").write(rig_text(n, scale))
        world = (f"synthetic: {{motion: free, seed: 1, prerender: {prerender}, "
                 f"subject: {ROOT}/configs/subjects/default.yaml}}\n")
        procs = []
        node_list = []
        for k in range(nodes):
            cams = [f"cam{i}" for i in range(n) if i % nodes == k]
            ep = f"tcp://127.0.0.1:{port + 10 + k}"
            path = os.path.join(d, f"node{k}.yaml")
            open(path, "w").write(
                "format: yubi.config/1\nrig: rig.yaml\n" f"fps: {fps}\n" "cameras: ["
                + ", ".join("{name: %s}" % c for c in cams) + "]\n" + world
                + f"server: {{pub: \"{ep}\"}}\n")
            node_list.append(f"  - {{name: node{k}, endpoint: \"{ep}\"}}")
            procs.append(subprocess.Popen([YUBI, "node", "--config", path, "--quiet"],
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        session = os.path.join(d, "session.yaml")
        open(session, "w").write(
            "format: yubi.config/1\nrig: rig.yaml\n"
            f"marker_set: {ROOT}/configs/markersets/two_finger.yaml\n"
            f"model: {ROOT}/configs/subjects/default.model.yaml\n" f"fps: {fps}\n"
            "nodes:\n" + "\n".join(node_list) + "\n")
        pub, ctl = f"tcp://127.0.0.1:{port}", f"tcp://127.0.0.1:{port + 1}"
        serve = subprocess.Popen([YUBI, "serve", "--http", "off",
                                  "--config", session, "--quiet", "--pub", pub,
                                  "--ctl", ctl], stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL)
        procs.append(serve)
        time.sleep(warmup)
        s0, t0 = status(ctl), time.monotonic()
        c0 = [cpu_seconds(p.pid) for p in procs]
        time.sleep(seconds)
        s1, t1 = status(ctl), time.monotonic()
        c1 = [cpu_seconds(p.pid) for p in procs]
        for p in procs:
            p.terminate()
        for p in procs:
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()
        dt = t1 - t0
        p0, p1 = s0["pipeline"], s1["pipeline"]
        sets = (p1["frames"] - p0["frames"]) / dt
        msgs = sum(s1["nodes"][k]["messages"] - s0["nodes"][k]["messages"] for k in s1["nodes"])
        byts = sum(s1["nodes"][k]["bytes"] - s0["nodes"][k]["bytes"] for k in s1["nodes"])
        frames = p1["frames"] - p0["frames"]
        node_lat = sorted(v["node_latency_us"] for v in s1["nodes"].values())
        delay = sorted(v["clock"]["offset_us"] for v in s1["nodes"].values())
        return {
            "cameras": n, "nodes": nodes, "fps": fps,
            "sets_s": sets,
            "unpublished_pct": max(0.0, 100 * (1 - sets / fps)),
            "incomplete_s": (p1["incomplete_sets"] - p0["incomplete_sets"]) / dt,
            "p50_ms": p1["latency_us"]["p50"] / 1000, "p99_ms": p1["latency_us"]["p99"] / 1000,
            "node_ms": node_lat[len(node_lat) // 2] / 1000,
            "link_ms": delay[len(delay) // 2] / 1000,
            "bytes_set": byts / frames if frames else 0,
            "bytes_cam": byts / frames / n if frames else 0,
            "msgs_s": msgs / dt,
            "cpu_nodes": sum(c1[i] - c0[i] for i in range(nodes)) / dt,
            "cpu_serve": (c1[-1] - c0[-1]) / dt,
            "streaming": sum(1 for c in s1["cameras"].values() if c["state"] == "streaming"),
        }
    finally:
        shutil.rmtree(d, ignore_errors=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cameras", type=int, nargs="+", default=[6, 12, 24])
    ap.add_argument("--nodes", type=int, default=4)
    ap.add_argument("--fps", type=float, default=240)
    ap.add_argument("--seconds", type=float, default=10)
    ap.add_argument("--warmup", type=float, default=6)
    ap.add_argument("--scale", type=float, default=1.0, help="image size (1: 1280x1024)")
    ap.add_argument("--prerender", type=int, default=24)
    ap.add_argument("--port", type=int, default=27800)
    a = ap.parse_args()
    if not os.access(YUBI, os.X_OK):
        sys.exit(f"{YUBI}: not built (cmake --build build --target yubi)")
    print("| cameras | nodes | Hz | sets/s | not published | incomplete/s | latency p50 / p99 ms "
          "| node grab→send ms | link ms | bytes/set | bytes/camera frame | CPU nodes / serve "
          "(cores) | streaming |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for n in a.cameras:
        r = run(n, a.nodes, a.fps, a.seconds, a.warmup, a.scale, a.prerender, a.port)
        print(f"| {r['cameras']} | {r['nodes']} | {r['fps']:.0f} | {r['sets_s']:.1f} "
              f"| {r['unpublished_pct']:.1f}% | {r['incomplete_s']:.1f} "
              f"| {r['p50_ms']:.2f} / {r['p99_ms']:.2f} | {r['node_ms']:.2f} | {r['link_ms']:.2f} "
              f"| {r['bytes_set']:.0f} | {r['bytes_cam']:.0f} "
              f"| {r['cpu_nodes']:.2f} / {r['cpu_serve']:.2f} | {r['streaming']}/{n} |",
              flush=True)


if __name__ == "__main__":
    main()
