#!/usr/bin/python3
"""Drives the live viewer in headless Chromium over the DevTools protocol (CDP) and checks, from the
page itself, what it shows against the service's own status (`yubi ctl status`).

  viewer_cdp.py --url http://127.0.0.1:PORT/ --ctl tcp://127.0.0.1:PORT --yubi build/bin/yubi
                [--replay] [--shots DIR] [--cameras 6] [--markers 9]

Exit 0 when every check passes, 1 with the failed checks named, 77 when Chromium is absent.
"""
import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
import base64

import websocket


class Cdp:
    def __init__(self, ws_url):
        self.ws = websocket.create_connection(ws_url, timeout=30)
        self.next_id = 0

    def call(self, method, **params):
        self.next_id += 1
        self.ws.send(json.dumps({"id": self.next_id, "method": method, "params": params}))
        while True:
            m = json.loads(self.ws.recv())
            if m.get("id") == self.next_id:
                if "error" in m:
                    raise RuntimeError(f"{method}: {m['error']}")
                return m.get("result", {})

    def eval(self, expr):
        r = self.call("Runtime.evaluate", expression=expr, returnByValue=True, awaitPromise=True)
        if "exceptionDetails" in r:
            raise RuntimeError(f"{expr}: {r['exceptionDetails']}")
        return r["result"].get("value")

    def wait(self, expr, seconds, what):
        end = time.time() + seconds
        while time.time() < end:
            if self.eval(expr):
                return True
            time.sleep(0.1)
        raise RuntimeError(f"timed out after {seconds} s waiting for {what} ({expr})")


def start_chromium(profile):
    exe = shutil.which("chromium")
    if not exe:
        print("SKIP: chromium is not installed (Debian's chromium package)")
        sys.exit(77)
    proc = subprocess.Popen(
        [exe, "--headless=new", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
         "--use-angle=swiftshader", "--no-first-run", "--disable-extensions",
         "--disable-background-networking", "--window-size=1400,1000",
         "--remote-debugging-port=0", f"--user-data-dir={profile}", "about:blank"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    end = time.time() + 30
    while time.time() < end:
        line = proc.stderr.readline()
        m = re.search(r"DevTools listening on (ws://\S+)", line)
        if m:
            return proc, m.group(1)
    proc.kill()
    raise RuntimeError("chromium did not start its DevTools endpoint")


def page_ws(browser_ws):
    port = re.search(r":(\d+)/", browser_ws).group(1)
    import urllib.request
    pages = json.load(urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list"))
    return next(p["webSocketDebuggerUrl"] for p in pages if p["type"] == "page")


def ctl_status(yubi, ctl):
    out = subprocess.run([yubi, "ctl", "--endpoint", ctl, "status"], capture_output=True, text=True,
                         timeout=10)
    return json.loads(out.stdout)


def screenshot(cdp, path, clip_expr):
    clip = cdp.eval(clip_expr)
    r = cdp.call("Page.captureScreenshot", format="png",
                 clip={"x": clip[0], "y": clip[1], "width": clip[2], "height": clip[3], "scale": 1})
    with open(path, "wb") as f:
        f.write(base64.b64decode(r["data"]))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--url", required=True)
    ap.add_argument("--ctl", required=True)
    ap.add_argument("--yubi", required=True)
    ap.add_argument("--replay", action="store_true")
    ap.add_argument("--shots")
    ap.add_argument("--cameras", type=int, default=6)
    ap.add_argument("--markers", type=int, default=9)
    a = ap.parse_args()
    failures = []

    def check(ok, what):
        print(("ok   " if ok else "FAIL ") + what)
        if not ok:
            failures.append(what)

    profile = tempfile.mkdtemp(prefix="yubi_viewer_chromium_")
    proc, browser = start_chromium(profile)
    try:
        cdp = Cdp(page_ws(browser))
        cdp.call("Page.enable")
        cdp.call("Page.navigate", url=a.url)
        v = "window.yubiViewer"
        click = (lambda button: cdp.eval(f"""new Promise(ok => {{
            const n = {v}.replies.length;
            document.getElementById('{button}').click();
            const t = setInterval(() => {{ if ({v}.replies.length > n) {{ clearInterval(t);
                ok({v}.replies[n].reply); }} }}, 20); }})"""))
        if a.replay:
            # The replay starts paused (yubi serve --paused): each step shows one more frame set.
            cdp.wait(f"{v} && {v}.hello !== null && {v}.frustums === {a.cameras}", 30, "the hello")
            check(cdp.eval(f"{v}.paused") is True, "the page knows the replay is paused")
            check(cdp.eval("document.getElementById('replay').hidden") is False,
                  "the page offers pause and step")
            frames = []
            for _ in range(3):
                r = click("step")
                cdp.wait(f"{v}.frame === {r.get('frame')}", 5, f"the stepped frame {r}")
                frames.append(r["frame"])
            check(r.get("ok") and r.get("paused") and frames[1] == frames[0] + 1 and
                  frames[2] == frames[1] + 1, f"step: one frame set at a time {frames}")
            time.sleep(0.6)
            check(cdp.eval(f"{v}.frame") == frames[2], "paused: the frame stays")
        else:
            cdp.wait(f"{v} && {v}.framesDrawn > 3", 30, "frames drawn")
            f0 = cdp.eval(f"{v}.frame")
            time.sleep(1.0)
            f1 = cdp.eval(f"{v}.frame")
            check(f1 > f0, f"the frame number advances ({f0} -> {f1})")
        check(cdp.eval(f"{v}.webgl") is True, "the 3-D view has WebGL")
        cdp.wait(f"{v}.markersShown === {a.markers}", 10, f"{a.markers} markers")
        check(cdp.eval(f"{v}.markersShown") == a.markers, f"{a.markers} markers in the 3-D view")
        check(cdp.eval(f"{v}.frustums") == a.cameras, f"{a.cameras} camera frustums")
        check(cdp.eval("document.querySelectorAll('#views .view canvas').length") == a.cameras,
              f"{a.cameras} camera views")
        sees = cdp.eval("[...document.querySelectorAll('#views .sees')].map(e => e.textContent)")
        check(all(s.startswith("sees J") for s in sees), f"every camera view names markers: {sees}")

        # The health panel against yubi ctl status, taken at the same moment.
        cdp.wait(f"{v}.status !== null && document.querySelectorAll('#cameras tr.cam').length"
                 f" === {a.cameras}", 10, "the health panel")
        if a.replay:
            time.sleep(1.2)  # a status after the last step
        page_status = cdp.eval(f"{v}.status")
        status = ctl_status(a.yubi, a.ctl)
        rows = cdp.eval("[...document.querySelectorAll('#cameras tr.cam')].map(r => "
                        "[...r.cells].map(c => c.textContent))")
        check([r[0] for r in rows] == list(status["cameras"].keys()),
              f"health: the cameras {[r[0] for r in rows]}")
        check([r[1] for r in rows] == [c["state"] for c in status["cameras"].values()],
              f"health: their states {[r[1] for r in rows]}")
        check(int(cdp.eval("document.getElementById('h-streaming').textContent")) ==
              status["cameras_streaming"], "health: cameras streaming")
        shown = int(cdp.eval("document.getElementById('h-frames').textContent"))
        # The panel and ctl each show a status of up to a second ago, taken apart: within about
        # two seconds' frames of each other, either way.
        lag = status["pipeline"]["frames"] - shown
        check(lag == 0 if a.replay else abs(lag) <= 2.5 * max(1, status["pipeline"]["fps"]),
              f"health: frame sets {shown} vs ctl {status['pipeline']['frames']}")
        check(int(cdp.eval("document.getElementById('h-incomplete').textContent")) ==
              page_status["pipeline"]["incomplete_sets"], "health: incomplete sets shown as sent")
        check(page_status["schema"] == status["schema"], "health: the same status schema")
        if not a.replay:
            # Camera 0's grey image, asked for with its view's button: a few a second, the camera's
            # size over the stated downscale, bright where the blobs are.
            cdp.eval("document.querySelector('#views .view button.image').click()")
            cdp.wait(f"{v}.images[0] && {v}.images[0].received >= 2", 10, "two images of camera 0")
            t0, n0 = time.time(), cdp.eval(f"{v}.images[0].received")
            time.sleep(2.0)
            n1 = cdp.eval(f"{v}.images[0].received")
            rate = (n1 - n0) / (time.time() - t0)
            check(rate <= 2.5, f"image: at a low rate ({rate:.1f} Hz)")
            im = cdp.eval(f"{v}.images[0]")
            cam = cdp.eval(f"{v}.hello.rig.cameras[0]")
            check(im["scale"] >= 1 and im["width"] == cam["width"] // im["scale"] and
                  im["height"] == cam["height"] // im["scale"],
                  f"image: {im['width']}x{im['height']} = the camera's "
                  f"{cam['width']}x{cam['height']} / {im['scale']}")
            spots = cdp.eval(f"""(() => {{
                const vw = window.yubiViewerViews[0], im = {v}.images[0];
                const c = document.createElement('canvas');
                c.width = im.width; c.height = im.height;
                const g = c.getContext('2d');
                g.drawImage(vw.img, 0, 0);
                const d = g.getImageData(0, 0, im.width, im.height).data;
                const at = (x, y) => d[4 * (y * im.width + x)];
                let sum = 0;
                for (let i = 0; i < d.length; i += 4) sum += d[i];
                const mean = sum / (d.length / 4);
                let bright = 0, n = 0;
                for (let i = 0; i + 2 < im.blobs.length; i += 3) {{
                  const x = Math.round(im.blobs[i] / im.scale), y = Math.round(im.blobs[i + 1] / im.scale);
                  let best = 0;
                  for (let dy = -3; dy <= 3; ++dy) for (let dx = -3; dx <= 3; ++dx) {{
                    const u = x + dx, w = y + dy;
                    if (u >= 0 && w >= 0 && u < im.width && w < im.height) best = Math.max(best, at(u, w));
                  }}
                  n += 1;
                  if (best > mean + 40) bright += 1;
                }}
                return [n, bright, mean];
              }})()""")
            check(spots[0] > 0 and spots[1] >= 0.8 * spots[0],
                  f"image: bright at {spots[1]} of {spots[0]} blobs (mean grey {spots[2]:.1f})")
        if a.shots:
            os.makedirs(a.shots, exist_ok=True)
            screenshot(cdp, os.path.join(a.shots, "view3d.png"),
                       "(r => [r.x, r.y, r.width, r.height])(document.getElementById('view3d')"
                       ".getBoundingClientRect())")
            screenshot(cdp, os.path.join(a.shots, "camera0.png"),
                       "(r => [r.x, r.y, r.width, r.height])(document.querySelector('#views .view')"
                       ".getBoundingClientRect())")
            screenshot(cdp, os.path.join(a.shots, "page.png"),
                       "[0, 0, window.innerWidth, document.body.scrollHeight]")
        errors = cdp.eval(f"{v}.errors")
        check(errors == [], f"no errors from the service: {errors}")
        if a.replay:
            r = click("pause")  # now "resume"
            check(r.get("ok") and not r.get("paused"), f"resume: {r}")
            cdp.wait(f"{v}.frame > {frames[2]}", 5, "the replay going on")
    finally:
        proc.kill()
        proc.wait()
        shutil.rmtree(profile, ignore_errors=True)
    if failures:
        print(f"{len(failures)} check(s) failed")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
