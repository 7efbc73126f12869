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
    p.add_argument("--chromium-arg", action="append", default=[],
                   help="one more Chromium argument (repeatable), e.g. --js-flags=--no-liftoff")
    p.add_argument("--first-visit", action="store_true",
                   help="the default page as a new visitor opens it (no address parameters, "
                        "WebGPU on) against `basins map` with no scene, every core")
    a = p.parse_args()
    if a.first_visit:
        return first_visit(a)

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
        first, finished, state = poll_until_finished(browser, url, a.patience)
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


def poll_until_finished(browser, url, patience):
    """Open `url`; seconds to the first computed pixel, to the finished map, and the last state."""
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
                return first, now, state
        if now > patience:
            sys.exit(f"the page did not finish within {patience} s: {state}")
        time.sleep(0.1)


def transfer_bytes(dist):
    """What a first visit downloads, raw and under gzip -9 (a compressing server)."""
    import gzip
    raw = packed = 0
    for folder, _, files in os.walk(dist):
        for name in files:
            with open(os.path.join(folder, name), "rb") as f:
                data = f.read()
            raw += len(data)
            packed += len(gzip.compress(data, 9))
    return raw, packed


def chromium_cpu():
    """CPU seconds so far of each kind of Chromium process (renderer: the
    page and its workers; gpu-process: drawing, SwiftShader; browser: the rest)."""
    tick = os.sysconf("SC_CLK_TCK")
    out = {}
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                args = f.read().split(b"\0")
            with open(f"/proc/{pid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if not args or b"chrom" not in args[0]:
            continue
        kind = next((a.split(b"=", 1)[1].decode() for a in args if a.startswith(b"--type=")),
                    "browser")
        kind = {"renderer": "renderer (page, workers)", "gpu-process": "gpu-process (drawing)"}.get(
            kind, kind)
        out[kind] = out.get(kind, 0.0) + (int(fields[11]) + int(fields[12])) / tick
    return out


def workers_summary(spans, end_ms):
    """Each worker's busy time, jobs and first job, from `basins.workerSpans()`."""
    lines = []
    for w in sorted({s[0] for s in spans}):
        mine = [s for s in spans if s[0] == w and s[4] == s[4]]
        busy = sum(s[4] - s[3] for s in mine)
        first = min((s[3] for s in mine), default=float("nan"))
        longest = max((s[4] - s[3] for s in mine), default=0)
        lines.append(f"worker {w}: {len(mine)} jobs, busy {busy / 1e3:.2f} s of "
                     f"{(end_ms - first) / 1e3:.2f} s from its first job at {first / 1e3:.2f} s, "
                     f"longest {longest / 1e3:.2f} s")
    return "\n".join(lines)


def first_visit(a):
    """The default page, no parameters, against `basins map` of the same default scene."""
    work = tempfile.mkdtemp(prefix="basins-web-first-")
    native_csv = os.path.join(work, "native.csv")
    t = time.time()
    subprocess.run([a.basins, "map", "--refine", "boundary", "--backend", "cpu",
                    "--data", native_csv, "-o", os.path.join(work, "native.png")],
                   check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    native_s = time.time() - t
    port = serve(a.dist)
    browser = WebDriver(["--headless=new", "--no-sandbox", "--window-size=1280,820",
                         "--disable-dev-shm-usage", "--enable-unsafe-webgpu"] + a.chromium_arg)
    try:
        before = chromium_cpu()
        first, finished, state = poll_until_finished(browser, f"http://127.0.0.1:{port}/",
                                                     a.patience)
        after = chromium_cpu()
        page_csv = browser.eval("return window.basins.csv();")
        cores = browser.eval("return navigator.hardwareConcurrency;")
        timeline = browser.eval("return window.basins.timeline();")
        spans = browser.eval("return window.basins.workerSpans();")
    finally:
        browser.close()
    with open(native_csv) as f:
        same = without_backend(f.read()) == without_backend(page_csv)
    with open(os.path.join(work, "page.csv"), "w") as f:
        f.write(page_csv)
    raw, packed = transfer_bytes(a.dist)
    print(f"first visit of the default page ({work}), {cores} logical cores")
    print(f"native basins map (the default scene, --refine boundary --backend cpu): {native_s:.1f} s")
    print(f"page ({state.get('backend')}): first pixel {first:.1f} s, finished {finished:.1f} s")
    print(f"status: {state.get('status')}")
    print("start-up: " + ", ".join(f"{what} {ms / 1e3:.2f} s" for what, ms in timeline))
    print(f"page thread: {state.get('frames')} frames, {state.get('uiMs', 0) / 1e3:.2f} s building them")
    print(workers_summary(spans, finished * 1e3))
    print("CPU while the page ran: " + ", ".join(
        f"{kind} {after[kind] - before.get(kind, 0.0):.2f} s" for kind in sorted(after)))
    with open(os.path.join(work, "spans.json"), "w") as f:
        json.dump(spans, f)
    print(f"ratio: {finished / native_s:.2f}x native")
    print(f"transfer: {raw} bytes, {packed} bytes under gzip -9")
    print("CSV: " + ("equal to native but for # backend" if same else "DIFFERS from native"))
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
