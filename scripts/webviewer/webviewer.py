"""Open a millbot bag in a local web build of Foxglove Studio and screenshot it with headless Chromium.

The web build is the prebuilt bundle in npm's ``@foxglove/studio-base`` (Foxglove Studio 1.48.0, MPL-2.0, the code
base Lichtblick was later forked from; npm has no Lichtblick web build, ``@lichtblick/suite`` is only the extension
API's typings). ``scripts/install_webviewer.sh`` installs it and React into ``.webviewer/``.

Everything stays on this machine: the server binds 127.0.0.1, and Chromium gets a dead loopback proxy for every
other host, so the page cannot reach anything else even if the bundle tried.

    python scripts/webviewer/webviewer.py serve BAG.mcap [--layout LAYOUT.json]   # prints the URL, serves until ^C
    python scripts/webviewer/webviewer.py shoot BAG.mcap -o shot.png [--layout ...]
"""

from __future__ import annotations

import argparse
import fcntl
import http.server
import json
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
VENDOR = Path(os.environ.get("MILLBOT_WEBVIEWER_DIR", ROOT / ".webviewer")) / "node_modules"
BUNDLE = VENDOR / "@foxglove" / "studio-base" / "assets" / "index.js"
DEFAULT_LAYOUT = HERE.parents[1] / "config" / "foxglove" / "millbot.json"  # the shipped 8-DOF layout
MIME = {".js": "text/javascript", ".wasm": "application/wasm", ".json": "application/json", ".html": "text/html"}


def chromium_path() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser")


def missing() -> str | None:
    """Why the viewer cannot run here, or None."""
    if not BUNDLE.is_file():
        return f"web build not installed ({BUNDLE} missing; run scripts/install_webviewer.sh)"
    if chromium_path() is None:
        return "chromium not installed (Debian package chromium; run scripts/install_webviewer.sh)"
    return None


class _Handler(http.server.BaseHTTPRequestHandler):
    """GET/HEAD of the page, the vendored packages, /bag.mcap and /layout.json, with byte ranges (the MCAP reader
    of the remote-file source insists on them)."""

    routes: dict[str, Path] = {}

    def log_message(self, *args) -> None:  # quiet
        pass

    def _resolve(self) -> Path | None:
        path = self.path.split("?", 1)[0]
        if path in ("/", "/index.html"):
            return HERE / "index.html"
        if path in self.routes:
            return self.routes[path]
        if path == "/viewer.js":
            return HERE / "viewer.js"
        if path.startswith("/vendor/"):
            target = (VENDOR / path[len("/vendor/") :]).resolve()
            if target.is_relative_to(VENDOR.resolve()) and target.is_file():
                return target
        return None

    def do_HEAD(self) -> None:
        self.do_GET(body=False)

    def do_GET(self, body: bool = True) -> None:
        target = self._resolve()
        if target is None or not target.is_file():
            self.send_error(404)
            return
        size = target.stat().st_size
        start, end = 0, size - 1
        ranged = self.headers.get("Range", "").startswith("bytes=")
        if ranged:
            first, _, last = self.headers["Range"][len("bytes=") :].split(",")[0].partition("-")
            if first:
                start, end = int(first), min(int(last) if last else size - 1, size - 1)
            else:
                start = max(size - int(last), 0)
            if start > end or start >= size:
                self.send_response(416)
                self.send_header("Content-Range", f"bytes */{size}")
                self.end_headers()
                return
        self.send_response(206 if ranged else 200)
        self.send_header("Content-Type", MIME.get(target.suffix, "application/octet-stream"))
        self.send_header("Accept-Ranges", "bytes")
        self.send_header("Content-Length", str(end - start + 1))
        self.send_header("Cache-Control", "no-store")
        if ranged:
            self.send_header("Content-Range", f"bytes {start}-{end}/{size}")
        self.end_headers()
        if not body:
            return
        with open(target, "rb") as f:
            f.seek(start)
            left = end - start + 1
            while left > 0:
                chunk = f.read(min(left, 1 << 20))
                if not chunk:
                    break
                try:
                    self.wfile.write(chunk)
                except (BrokenPipeError, ConnectionResetError):
                    return
                left -= len(chunk)


class Server:
    """The viewer on http://127.0.0.1:PORT/ in a background thread (``with Server(bag) as s: s.url``)."""

    def __init__(self, bag: Path, layout: Path = DEFAULT_LAYOUT, port: int = 0) -> None:
        handler = type("Handler", (_Handler,), {"routes": {"/bag.mcap": Path(bag), "/layout.json": Path(layout)}})
        self.httpd = http.server.ThreadingHTTPServer(("127.0.0.1", port), handler)
        self.httpd.daemon_threads = True
        self.base = f"http://127.0.0.1:{self.httpd.server_address[1]}/"
        self.url = f"{self.base}?layoutId=millbot&ds=remote-file&ds.url={self.base}bag.mcap"
        self.thread = threading.Thread(target=self.httpd.serve_forever, daemon=True)

    def __enter__(self) -> Server:
        self.thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()


class Chromium:
    """Headless Chromium driven over the DevTools protocol on a pipe (--remote-debugging-pipe: fd 3 in, fd 4 out)."""

    def __init__(self, width: int = 1280, height: int = 800) -> None:
        self.profile = tempfile.mkdtemp(prefix="millbot-chromium-")
        self._stderr = open(Path(self.profile) / "stderr.log", "wb")  # noqa: SIM115 (closed in close())
        to_child_r, self._to_child = os.pipe()
        self._from_child, from_child_w = os.pipe()
        # the child's ends above fd 10 first, so that moving them to 3 and 4 cannot overwrite one another
        high_r, high_w = fcntl.fcntl(to_child_r, fcntl.F_DUPFD, 10), fcntl.fcntl(from_child_w, fcntl.F_DUPFD, 10)
        os.close(to_child_r)
        os.close(from_child_w)

        def fds() -> None:  # in the child, before close_fds, which keeps pass_fds
            os.dup2(high_r, 3)
            os.dup2(high_w, 4)

        args = [
            chromium_path() or "chromium",
            "--headless=new",
            "--no-sandbox",
            "--remote-debugging-pipe",
            f"--user-data-dir={self.profile}",
            f"--window-size={width},{height}",
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            "--proxy-server=http://127.0.0.1:9",  # every non-loopback request dies at a closed loopback port
            "--no-first-run",
            "--no-default-browser-check",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--disable-extensions",
            "--disable-dev-shm-usage",
            "about:blank",
        ]
        self.proc = subprocess.Popen(
            args,
            preexec_fn=fds,
            pass_fds=(3, 4),
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=self._stderr,
        )
        os.close(high_r)
        os.close(high_w)
        self._buffer = b""
        self._next_id = 0
        self.events: list[dict] = []
        self.console: list[str] = []
        self.requests: list[str] = []  # every URL the pages asked for

    def _read_message(self, deadline: float) -> dict:
        while b"\0" not in self._buffer:
            if time.monotonic() > deadline:
                raise TimeoutError("no answer from chromium")
            chunk = os.read(self._from_child, 1 << 20)
            if not chunk:
                err = (Path(self.profile) / "stderr.log").read_text(errors="replace")[-2000:]
                raise RuntimeError(f"chromium closed the DevTools pipe (exit {self.proc.poll()}): {err}")
            self._buffer += chunk
        raw, self._buffer = self._buffer.split(b"\0", 1)
        return json.loads(raw)

    def call(self, method: str, params: dict | None = None, session: str | None = None, timeout: float = 60) -> dict:
        self._next_id += 1
        message = {"id": self._next_id, "method": method, "params": params or {}}
        if session:
            message["sessionId"] = session
        os.write(self._to_child, json.dumps(message).encode() + b"\0")
        deadline = time.monotonic() + timeout
        while True:
            reply = self._read_message(deadline)
            if reply.get("id") == self._next_id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply.get("result", {})
            self._event(reply)

    def _event(self, event: dict) -> None:
        method, params = event.get("method"), event.get("params", {})
        if method == "Network.requestWillBeSent":
            self.requests.append(params["request"]["url"])
        elif method == "Runtime.consoleAPICalled":
            text = " ".join(str(a.get("value", a.get("description", ""))) for a in params.get("args", []))
            self.console.append(f"{params.get('type')}: {text}"[:500])
        elif method == "Runtime.exceptionThrown":
            self.console.append(f"exception: {params['exceptionDetails'].get('exception', {}).get('description')}")
        elif method == "Log.entryAdded":
            entry = params.get("entry", {})
            self.console.append(f"log {entry.get('level')}: {entry.get('text')} {entry.get('url', '')}"[:500])

    def open(self, url: str, width: int = 1280, height: int = 800) -> str:
        """A new page at ``url``; returns its DevTools session id."""
        target = self.call("Target.createTarget", {"url": "about:blank"})["targetId"]
        session = self.call("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
        for method in ("Page.enable", "Runtime.enable", "Log.enable", "Network.enable"):
            self.call(method, session=session)
        self.call(
            "Emulation.setDeviceMetricsOverride",
            {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": False},
            session=session,
        )
        self.call("Page.navigate", {"url": url}, session=session)
        return session

    def screenshot(self, session: str) -> bytes:
        import base64

        data = self.call("Page.captureScreenshot", {"format": "png"}, session=session)["data"]
        return base64.b64decode(data)

    def evaluate(self, session: str, expression: str):
        result = self.call("Runtime.evaluate", {"expression": expression, "returnByValue": True}, session=session)
        return result.get("result", {}).get("value")

    def close(self) -> None:
        try:
            self.call("Browser.close", timeout=5)
        except Exception:
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        for fd in (self._to_child, self._from_child):
            try:
                os.close(fd)
            except OSError:
                pass
        self._stderr.close()
        shutil.rmtree(self.profile, ignore_errors=True)

    def __enter__(self) -> Chromium:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def robot_pixels(png: bytes, box: tuple[int, int, int, int] | None = None, erosion: int = 4) -> int:
    """Pixels of the robot in a screenshot: Foxglove's 3-D panel draws URDF visuals without a material in white,
    shaded by its lights. Near-white pixels that stay after ``erosion`` rounds of 4-neighbour erosion are solid
    surfaces at least 2*erosion+1 pixels across; text (frame labels, the UI) and thin lines (grid, axes, paths) do
    not survive that, the cylinders of the links do. ``box`` (left, top, right, bottom) limits the count to the 3-D
    panel's canvas."""
    import io

    import numpy as np
    from PIL import Image

    rgb = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
    if box is not None:
        left, top, right, bottom = box
        rgb = rgb[top:bottom, left:right]
    high, low = rgb.max(axis=-1), rgb.min(axis=-1)
    mask = (low >= 140) & (high - low <= 45)
    for _ in range(erosion):
        kept = mask.copy()
        kept[1:, :] &= mask[:-1, :]
        kept[:-1, :] &= mask[1:, :]
        kept[:, 1:] &= mask[:, :-1]
        kept[:, :-1] &= mask[:, 1:]
        kept[0, :] = kept[-1, :] = kept[:, 0] = kept[:, -1] = False
        mask = kept
    return int(mask.sum())


def test_view(layout: dict) -> dict:
    """The layout with the 3-D panels' frame labels hidden (white text the robot criterion must not count)."""
    layout = json.loads(json.dumps(layout))
    for panel_id, config in layout.get("configById", {}).items():
        if panel_id.startswith("3D!"):
            config.setdefault("scene", {}).setdefault("transforms", {})["showLabel"] = False
    return layout


def local_url(url: str) -> bool:
    """A URL that stays on this machine (or in the page)."""
    return url.startswith(("http://127.0.0.1:", "data:", "blob:", "about:", "chrome-extension:"))


CANVAS_BOX = """(() => {
  let best = null;
  for (const c of document.querySelectorAll("canvas")) {
    const r = c.getBoundingClientRect();
    if (!best || r.width * r.height > best.width * best.height) best = r;
  }
  return best && best.width * best.height > 40000
    ? [Math.ceil(best.left), Math.ceil(best.top), Math.floor(best.right), Math.floor(best.bottom)] : null;
})()"""


def shoot(bag: Path, out: Path, layout: Path = DEFAULT_LAYOUT, timeout: float = 120, min_pixels: int = 1500) -> dict:
    """Serve ``bag`` with ``layout`` (its test view), open it in headless Chromium, and save a screenshot once the
    robot is drawn (``min_pixels`` robot pixels in the largest canvas, the 3-D panel) or the time-out passes;
    returns what happened."""
    started = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="millbot-webviewer-") as tmp:
        view = Path(tmp) / "layout.json"
        view.write_text(json.dumps(test_view(json.loads(Path(layout).read_text()))))
        with Server(bag, view) as server, Chromium() as browser:
            session = browser.open(server.url)
            best, box, first_seen = (-1, b""), None, None
            while time.monotonic() - started < timeout:
                time.sleep(2)
                box = browser.evaluate(session, CANVAS_BOX)
                png = browser.screenshot(session)
                pixels = robot_pixels(png, tuple(box)) if box else 0
                if pixels >= best[0]:  # the latest of the best, so a failure shows the page as it ended
                    best = (pixels, png)
                if pixels >= min_pixels:
                    first_seen = round(time.monotonic() - started, 1)
                    time.sleep(2)  # let the frame settle, then keep that one
                    png = browser.screenshot(session)
                    best = (robot_pixels(png, tuple(box)), png)
                    break
            out.parent.mkdir(parents=True, exist_ok=True)
            out.write_bytes(best[1])
            return {
                "robot_pixels": best[0],
                "robot_seen_after_s": first_seen,
                "seconds": round(time.monotonic() - started, 1),
                "canvas_box": box,
                "url": server.url,
                "title": browser.evaluate(session, "document.title"),
                "console": browser.console[-40:],
                "foreign_requests": sorted({u for u in browser.requests if not local_url(u)}),
            }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    for name in ("serve", "shoot"):
        p = sub.add_parser(name)
        p.add_argument("bag", type=Path, help="an .mcap file")
        p.add_argument("--layout", type=Path, default=DEFAULT_LAYOUT)
        if name == "serve":
            p.add_argument("--port", type=int, default=8080)
        else:
            p.add_argument("-o", "--out", type=Path, required=True)
            p.add_argument("--timeout", type=float, default=120)
    args = parser.parse_args(argv)
    why = missing()
    if why and (args.command == "shoot" or not BUNDLE.is_file()):
        print(f"error: {why}", file=sys.stderr)
        return 2
    if args.command == "serve":
        with Server(args.bag, args.layout, args.port) as server:
            print(server.url, flush=True)
            try:
                server.thread.join()
            except KeyboardInterrupt:
                pass
        return 0
    result = shoot(args.bag, args.out, args.layout, args.timeout)
    print(json.dumps(result, indent=2))
    return 0 if result["robot_pixels"] >= 1500 else 1


if __name__ == "__main__":
    sys.exit(main())
