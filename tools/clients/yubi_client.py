#!/usr/bin/python3
"""Example client for the yubi stream (docs/protocol.md), using Debian's python3-zmq.

    /usr/bin/python3 tools/clients/yubi_client.py [--endpoint tcp://127.0.0.1:7720] [--count N]
    /usr/bin/python3 tools/clients/yubi_client.py --ctl tcp://127.0.0.1:7721 status

Prints one line a frame: frame number, latency, the labelled markers (a marker filled by the model
while hidden is marked *), the finger flexion angles and the model's error, or with --json the
messages as received. Reads yubi.frame/1 and yubi.frame/2.
"""
import argparse
import json
import sys

import zmq


def frames(endpoint, topic="frame", timeout_s=5.0, context=None):
    """Yields (topic, message dict) from a yubi PUB endpoint; stops after timeout_s of silence."""
    ctx = context or zmq.Context.instance()
    sub = ctx.socket(zmq.SUB)
    sub.setsockopt(zmq.LINGER, 0)
    sub.setsockopt_string(zmq.SUBSCRIBE, topic)
    sub.connect(endpoint)
    poller = zmq.Poller()
    poller.register(sub, zmq.POLLIN)
    try:
        while True:
            if not poller.poll(int(timeout_s * 1000)):
                return
            parts = sub.recv_multipart()
            if len(parts) != 2:
                continue
            yield parts[0].decode(), json.loads(parts[1])
    finally:
        sub.close()


FLEXIONS = ("index_mp", "index_pip", "index_dip", "thumb_cm", "thumb_mp", "thumb_ip")


def summary(msg):
    """One line for a frame message: markers (* = not measured), flexion (deg), model error."""
    def mark(m):
        star = "" if m.get("source", "measured") == "measured" else "*"
        return f"{m['label']}{star}=({m['pos'][0]:.1f},{m['pos'][1]:.1f},{m['pos'][2]:.1f})"
    text = f"frame {msg['frame']} latency {msg['latency_us']} us " + " ".join(mark(m) for m in msg["markers"])
    if msg.get("dropped_sets"):
        text += f" | {msg['dropped_sets']} sets dropped"
    flexion = msg.get("flexion_deg")
    if flexion:
        text += " | flexion " + " ".join(
            f"{k}={flexion[k]:.0f}" if flexion.get(k) is not None else f"{k}=-" for k in FLEXIONS)
    model = msg.get("model")
    if model and model.get("rms_error_mm") is not None:
        text += f" | model error {model['rms_error_mm']:.1f} mm"
    if model and model.get("filled"):
        text += f", {model['filled']} filled"
    return text


def control(endpoint, request, timeout_s=3.0):
    """Sends one control request (a dict) and returns the reply dict."""
    ctx = zmq.Context.instance()
    req = ctx.socket(zmq.REQ)
    req.setsockopt(zmq.LINGER, 0)
    req.connect(endpoint)
    try:
        req.send_string(json.dumps(request))
        if not req.poll(int(timeout_s * 1000)):
            raise TimeoutError(f"{endpoint}: no reply within {timeout_s} s (is yubi serve running?)")
        return json.loads(req.recv_string())
    finally:
        req.close()


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--endpoint", default="tcp://127.0.0.1:7720", help="stream endpoint")
    ap.add_argument("--count", type=int, default=0, help="stop after this many frames")
    ap.add_argument("--timeout", type=float, default=5.0, help="give up after this many silent seconds")
    ap.add_argument("--json", action="store_true", help="print messages as received")
    ap.add_argument("--ctl", help="control endpoint: send the command instead of subscribing")
    ap.add_argument("command", nargs="*", help="with --ctl: status | record-start DIR | record-stop | shutdown")
    args = ap.parse_args()
    if args.ctl:
        if not args.command:
            ap.error("--ctl needs a command")
        request = {"cmd": args.command[0]}
        if args.command[0] == "record-start":
            if len(args.command) < 2:
                ap.error("record-start needs a folder")
            request["dir"] = args.command[1]
        reply = control(args.ctl, request, args.timeout)
        print(json.dumps(reply))
        return 0 if reply.get("ok") else 1
    n = 0
    for topic, msg in frames(args.endpoint, "frame", args.timeout):
        if args.json:
            print(json.dumps(msg, separators=(",", ":")))
        else:
            print(summary(msg))
        sys.stdout.flush()
        n += 1
        if args.count and n >= args.count:
            break
    if n == 0:
        print(f"{args.endpoint}: no frame within {args.timeout} s (is yubi serve running?)", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
