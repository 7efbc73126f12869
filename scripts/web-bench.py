#!/usr/bin/env python3
"""The browser explorer against native `basins map`, on the same machine, in one run.

    scripts/web-bench.py [--size 64] [--preset quick] [--workers 2] [--backend cpu]

Writes the Fig. 2 slice (assets/scenes/fig2-b1.toml) at SIZE x SIZE under
PRESET, times `basins map SCENE --refine boundary --backend cpu --threads
WORKERS` (the native CPU engine), then serves DIST (scripts/web.sh build) on
127.0.0.1, opens the page in headless Chromium under chromedriver with
`?workers=WORKERS&backend=BACKEND#scene=...`, polls `basins.state()` every
0.1 s from the navigation, and reports the time to the first computed pixel,
to the finished map, the ratio to native, and whether `basins.csv()` equals
the native CSV but for its `# backend` line. A benchmark, not a test: the
numbers go in docs/web.md. Needs only Python's standard library, Debian's
chromium and chromium-driver, and a release build of `basins`.
"""

import argparse
import functools
import http.server
import json
import os
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.parse
import urllib.request

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def serve(directory):
    """A quiet static server on a free port, on a daemon thread."""

    class Quiet(http.server.SimpleHTTPRequestHandler):
        extensions_map = {**http.server.SimpleHTTPRequestHandler.extensions_map,
                          ".wasm": "application/wasm", ".js": "text/javascript"}

        def log_message(self, *args):
            pass

    port = free_port()
    handler = functools.partial(Quiet, directory=directory)
    server = http.server.ThreadingHTTPServer(("127.0.0.1", port), handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return port


class WebDriver:
    """Plain W3C WebDriver over HTTP: a session, a URL, a script."""

    def __init__(self, chromium_args):
        self.port = free_port()
        self.driver = subprocess.Popen(["chromedriver", f"--port={self.port}"],
                                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        self.base = f"http://127.0.0.1:{self.port}"
        deadline = time.time() + 30
        while True:
            try:
                urllib.request.urlopen(self.base + "/status", timeout=1)
                break
            except OSError:
                if time.time() > deadline:
                    sys.exit("chromedriver did not start (apt-get install chromium chromium-driver)")
                time.sleep(0.1)
        caps = {"capabilities": {"alwaysMatch": {"goog:chromeOptions": {
            "binary": "/usr/bin/chromium", "args": chromium_args}}}}
        self.session = self.post("/session", caps)["sessionId"]

    def post(self, path, body):
        request = urllib.request.Request(self.base + path, data=json.dumps(body).encode(),
                                         headers={"Content-Type": "application/json"})
        with urllib.request.urlopen(request) as reply:
            return json.load(reply)["value"]

    def open(self, url):
        self.post(f"/session/{self.session}/url", {"url": url})

    def eval(self, script):
        return self.post(f"/session/{self.session}/execute/sync", {"script": script, "args": []})

    def close(self):
        try:
            request = urllib.request.Request(f"{self.base}/session/{self.session}", method="DELETE")
            urllib.request.urlopen(request)
        finally:
            self.driver.kill()
            self.driver.wait()


def scene_text(size, preset):
    with open(os.path.join(ROOT, "assets/scenes/fig2-b1.toml")) as f:
        text = f.read()
    text = text.replace('preset = "fast"', f'preset = "{preset}"')
    return text.replace("width = 32", f"width = {size}").replace("height = 32", f"height = {size}")


def without_backend(csv):
    return [line for line in csv.splitlines() if not line.startswith("# backend")]


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--size", type=int, default=64)
    p.add_argument("--preset", default="quick")
    p.add_argument("--workers", type=int, default=2, help="Web Workers, and native threads")
    p.add_argument("--backend", default="cpu", help="the page's ?backend= (cpu, gpu, auto)")
    p.add_argument("--dist", default=os.path.join(ROOT, "web/dist"))
    p.add_argument("--basins", default=os.path.join(ROOT, "target/release/basins"))
    p.add_argument("--patience", type=float, default=1200, help="seconds to wait for the page")
    a = p.parse_args()

    work = tempfile.mkdtemp(prefix="basins-web-bench-")
    text = scene_text(a.size, a.preset)
    scene = os.path.join(work, "scene.toml")
    with open(scene, "w") as f:
        f.write(text)
    native_csv = os.path.join(work, "native.csv")
    t = time.time()
    subprocess.run([a.basins, "map", scene, "--refine", "boundary", "--backend", "cpu",
                    "--threads", str(a.workers), "--data", native_csv,
                    "-o", os.path.join(work, "native.png")],
                   check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    native_s = time.time() - t

    port = serve(a.dist)
    args = ["--headless=new", "--no-sandbox", "--window-size=1280,820", "--disable-dev-shm-usage"]
    if a.backend != "cpu":
        args.append("--enable-unsafe-webgpu")
    browser = WebDriver(args)
    try:
        url = (f"http://127.0.0.1:{port}/?workers={a.workers}&backend={a.backend}"
               f"#scene={urllib.parse.quote(text, safe='')}")
        t0 = time.time()
        browser.open(url)
        first = None
        while True:
            state = browser.eval("return window.basins ? window.basins.state() : null;")
            now = time.time() - t0
            if state:
                if state.get("error"):
                    sys.exit(f"the page failed: {state['error']}")
                if first is None and state.get("computed", 0) > 0:
                    first = now
                if state.get("finished"):
                    break
            if now > a.patience:
                sys.exit(f"the page did not finish within {a.patience} s: {state}")
            time.sleep(0.1)
        finished = now
        page_csv = browser.eval("return window.basins.csv();")
        lanes = browser.eval("return window.basins.lanes ? window.basins.lanes() : null;")
        backend = state.get("backend")
    finally:
        browser.close()
    with open(native_csv) as f:
        same = without_backend(f.read()) == without_backend(page_csv)
    with open(os.path.join(work, "page.csv"), "w") as f:
        f.write(page_csv)
    print(f"Fig. 2 slice, {a.size} x {a.size} {a.preset}, boundary refinement ({work})")
    print(f"native basins map, {a.workers} threads: {native_s:.1f} s")
    print(f"page ({backend}; lanes {lanes and lanes.get('kind')}), {a.workers} workers: "
          f"first pixel {first:.1f} s, finished {finished:.1f} s "
          f"({finished / native_s:.2f}x native)")
    print("CSV: " + ("equal to native but for # backend" if same else "DIFFERS from native"))
    return 0 if same or a.backend != "cpu" else 1


if __name__ == "__main__":
    sys.exit(main())
