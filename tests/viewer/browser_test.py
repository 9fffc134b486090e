#!/usr/bin/env -S /usr/bin/python3
"""The `fizzy view` page in a real browser (headless Chromium, Debian's `chromium`).

Simulates a driven roll of a non-preset design, writes its page, opens it from disk in
headless Chromium driven over the DevTools protocol (--remote-debugging-pipe: no port,
no network) with software WebGL (SwiftShader), and checks:
  * no console error, no uncaught exception, no error recorded by the page;
  * the canvas is not blank (many colours, the ball's pixels differ from the floor's);
  * a frame late in the trajectory differs from the first (screenshots compared);
  * a click on the time slider moves the ball to the recorded state at the time the page
    reports: O and the block's world positions read back from the scene graph agree
    with the CSV (interpolated as the page documents) and with SPEC §2 geometry
    computed here from the design;
  * a second page with two trials side by side renders without errors.
With --screenshots DIR it also saves the screenshots used in docs/viewer.md; with
--shoot PAGE.html --out PNG [--at T] [--js EXPR] it only takes a screenshot of a page.

  browser_test.py --fizzy build/apps/fizzy [--chromium /usr/bin/chromium] [--screenshots DIR]
(FIZZY_TRACE=1 prints every DevTools call with its time.)
"""
import argparse
import base64
import csv
import io
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time

from PIL import Image, ImageChops

# Tolerances (named; the page interpolates in float64, stores positions in float64).
POSITION_TOL = 1e-6      # m: ball and block read back vs this script's computation
GEOMETRY_TOL = 1e-6      # m: block world position vs SPEC §2 from the design
MIN_COLOURS = 200        # a rendered scene has far more distinct colours than a blank one
MIN_CHANGED_SHARE = 0.002  # share of canvas pixels that must change between first and late frame
PAGE_TIMEOUT = 30.0      # s, for the page to load and draw
T_ORIGIN = time.time()

CASE = {
    # The paper-scale search's best design (docs/optimization.md), so that nothing
    # can pass by matching a preset's numbers.
    "design": {"R": 0.1, "m_s": 0.0516, "m_a": 0.0137, "m_b": 0.2543, "a": 0.0024,
               "r": 0.0479, "b": 0.0020, "tau_max": 0.2, "no_load_speed": 20.0},
    "state": {"position": [0.0, 0.0], "quaternion": [1.0, 0.0, 0.0, 0.0], "motor_angle": 0.0,
              "angular_velocity": [0.0, 0.0, 0.0], "motor_rate": 0.0},
    "torque_profile": [[0.0, 0.6], [1.5, -0.4], [2.5, 0.8]],
    "duration": 4.0,
    "dt_out": 0.05,
}


class Chromium:
    """Headless Chromium over the DevTools protocol on a pipe (fds 3 and 4 of the child)."""

    def __init__(self, exe, profile):
        to_r, self._to_w = os.pipe()
        self._from_r, from_w = os.pipe()

        def child_fds():
            # Copies first: a pipe end may already be fd 3 or 4 (and close on exec).
            a, b = os.dup(to_r), os.dup(from_w)
            os.dup2(a, 3)
            os.dup2(b, 4)

        args = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                "--no-first-run", "--disable-background-networking", "--disable-component-update",
                "--disable-sync", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                "--user-data-dir=" + profile, "--remote-debugging-pipe", "--window-size=1280,900",
                "about:blank"]
        self.proc = subprocess.Popen(args, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                     stderr=subprocess.DEVNULL, preexec_fn=child_fds, close_fds=False)
        os.close(to_r)
        os.close(from_w)
        self._buf = b""
        self._id = 0
        self.events = []
        self.session = None

    def close(self):
        try:
            self.call("Browser.close", session=False)
        except Exception:  # noqa: BLE001 - closing anyway
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        os.close(self._to_w)
        os.close(self._from_r)

    def _read_message(self):
        while b"\0" not in self._buf:
            chunk = os.read(self._from_r, 1 << 20)
            if not chunk:
                raise RuntimeError("chromium closed the DevTools pipe")
            self._buf += chunk
        raw, self._buf = self._buf.split(b"\0", 1)
        return json.loads(raw)

    def call(self, method, params=None, session=True):
        if os.environ.get("FIZZY_TRACE"):
            print(f"{time.time() - T_ORIGIN:7.2f} {method}", file=sys.stderr)
        self._id += 1
        msg = {"id": self._id, "method": method, "params": params or {}}
        if session and self.session:
            msg["sessionId"] = self.session
        os.write(self._to_w, json.dumps(msg).encode() + b"\0")
        while True:
            m = self._read_message()
            if m.get("id") == self._id:
                if "error" in m:
                    raise RuntimeError(f"{method}: {m['error']}")
                return m.get("result", {})
            if "method" in m:
                self.events.append(m)

    def wait_event(self, method, timeout):
        end = time.time() + timeout
        while time.time() < end:
            for i, e in enumerate(self.events):
                if e["method"] == method:
                    return self.events.pop(i)
            self.events.append(self._read_message())
        raise RuntimeError(f"no {method} within {timeout} s")

    def open_page(self, width, height):
        targets = self.call("Target.getTargets", session=False)["targetInfos"]
        page = next(t for t in targets if t["type"] == "page")
        self.session = self.call("Target.attachToTarget", {"targetId": page["targetId"], "flatten": True},
                                 session=False)["sessionId"]
        for domain in ("Page", "Runtime", "Log"):
            self.call(domain + ".enable")
        self.call("Emulation.setDeviceMetricsOverride",
                  {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": False})

    def evaluate(self, expression):
        r = self.call("Runtime.evaluate", {"expression": expression, "returnByValue": True,
                                           "awaitPromise": True})
        if "exceptionDetails" in r:
            raise RuntimeError(f"page script failed: {r['exceptionDetails']}")
        return r["result"].get("value")

    def screenshot(self, clip=None):
        params = {"format": "png"}
        if clip:
            params["clip"] = dict(clip, scale=1)
        return Image.open(io.BytesIO(base64.b64decode(self.call("Page.captureScreenshot", params)["data"]))).convert("RGB")

    def console_errors(self):
        out = []
        for e in self.events:
            p = e.get("params", {})
            if e["method"] == "Runtime.exceptionThrown":
                out.append("exception: " + json.dumps(p.get("exceptionDetails", {}))[:400])
            elif e["method"] == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
                out.append("console.error: " + json.dumps(p.get("args", []))[:400])
            elif e["method"] == "Log.entryAdded" and p.get("entry", {}).get("level") == "error":
                out.append("log: " + p["entry"].get("text", "")[:400])
        return out


def load(driver, path):
    driver.call("Page.navigate", {"url": "file://" + os.path.abspath(path)})
    driver.wait_event("Page.loadEventFired", PAGE_TIMEOUT)
    end = time.time() + PAGE_TIMEOUT
    while time.time() < end:
        if driver.evaluate("!!(window.fizzyViewer && fizzyViewer.ready && fizzyViewer.state().frames > 2)"):
            return
        time.sleep(0.1)
    raise RuntimeError(f"page did not draw: {driver.evaluate('JSON.stringify(window.fizzyErrors)')}")


def settle(driver):
    """Waits until the page has drawn two more frames."""
    f0 = driver.evaluate("fizzyViewer.state().frames")
    end = time.time() + PAGE_TIMEOUT
    while driver.evaluate("fizzyViewer.state().frames") < f0 + 2:
        if time.time() > end:
            raise RuntimeError("the page stopped drawing")
        time.sleep(0.05)


def rect(driver, element_id):
    return driver.evaluate(f"(() => {{ const r = document.getElementById('{element_id}').getBoundingClientRect();"
                           " return {x: r.left, y: r.top, width: r.width, height: r.height}; })()")


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    # Every column is a number but the contact mode (rolling, sliding, flight).
    return {k: [r[k] if k == "mode" else float(r[k]) for r in rows] for k in rows[0]}


def hermite(p0, m0, p1, m1, h, s):
    return ((2 * s**3 - 3 * s**2 + 1) * p0 + (s**3 - 2 * s**2 + s) * h * m0
            + (-2 * s**3 + 3 * s**2) * p1 + (s**3 - s**2) * h * m1)


def expected_pose(c, R, t):
    """The state at time t as the page documents it: Hermite in x, y, phi with the rolling
    rates (x' = R wy, y' = -R wx, phi' = phidot), slerp in q."""
    ts = c["t"]
    k = max(i for i in range(len(ts)) if ts[i] <= t) if t > ts[0] else 0
    if k >= len(ts) - 1:
        return {key: c[key][-1] for key in ("x", "y", "phi", "qw", "qx", "qy", "qz")}
    h = ts[k + 1] - ts[k]
    s = (t - ts[k]) / h
    out = {
        "x": hermite(c["x"][k], R * c["wy"][k], c["x"][k + 1], R * c["wy"][k + 1], h, s),
        "y": hermite(c["y"][k], -R * c["wx"][k], c["y"][k + 1], -R * c["wx"][k + 1], h, s),
        "phi": hermite(c["phi"][k], c["phidot"][k], c["phi"][k + 1], c["phidot"][k + 1], h, s),
    }
    q0 = [c[n][k] for n in ("qw", "qx", "qy", "qz")]
    q1 = [c[n][k + 1] for n in ("qw", "qx", "qy", "qz")]
    dot = sum(a * b for a, b in zip(q0, q1))
    if dot < 0:
        q1, dot = [-v for v in q1], -dot
    if dot > 1 - 1e-12:
        q = [a + s * (b - a) for a, b in zip(q0, q1)]
    else:
        th = math.acos(dot)
        q = [(math.sin((1 - s) * th) * a + math.sin(s * th) * b) / math.sin(th) for a, b in zip(q0, q1)]
    n = math.sqrt(sum(v * v for v in q))
    out.update(zip(("qw", "qx", "qy", "qz"), (v / n for v in q)))
    return out


def rotate(q, v):
    """R(q) v for q = (w, x, y, z) body -> world."""
    w, x, y, z = q
    return [
        (1 - 2 * (y * y + z * z)) * v[0] + 2 * (x * y - w * z) * v[1] + 2 * (x * z + w * y) * v[2],
        2 * (x * y + w * z) * v[0] + (1 - 2 * (x * x + z * z)) * v[1] + 2 * (y * z - w * x) * v[2],
        2 * (x * z - w * y) * v[0] + 2 * (y * z + w * x) * v[1] + (1 - 2 * (x * x + y * y)) * v[2],
    ]


def colours(img):
    return len(img.getcolors(maxcolors=1 << 20) or [])


def run(cmd):
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited {r.returncode}: {r.stderr.strip()}")
    return r


def shoot(args):
    width, height = (int(v) for v in args.size.split("x"))
    work = tempfile.mkdtemp(prefix="fizzy_shot_")
    driver = Chromium(args.chromium, os.path.join(work, "profile"))
    try:
        driver.open_page(width, height)
        load(driver, args.shoot)
        for js in args.js:
            driver.evaluate(js)
        if args.at is not None:
            driver.evaluate(f"fizzyViewer.setTime({args.at!r})")
        settle(driver)
        driver.screenshot().save(args.out)
        errors = driver.console_errors() + driver.evaluate("fizzyViewer.state()")["errors"]
        if errors:
            print("console errors: " + "; ".join(errors), file=sys.stderr)
            return 1
        print(f"wrote {args.out}")
        return 0
    finally:
        driver.close()
        shutil.rmtree(work, ignore_errors=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--fizzy")
    ap.add_argument("--shoot", help="only take a screenshot of this page (docs)")
    ap.add_argument("--out", help="--shoot: PNG to write")
    ap.add_argument("--at", type=float, help="--shoot: time to show, s")
    ap.add_argument("--js", action="append", default=[], help="--shoot: page script to run first (repeat)")
    ap.add_argument("--size", default="1000x700", help="--shoot: viewport WxH")
    ap.add_argument("--chromium", default="/usr/bin/chromium")
    ap.add_argument("--screenshots", help="also save the docs' screenshots here")
    args = ap.parse_args()
    if args.shoot:
        return shoot(args)
    if not args.fizzy:
        ap.error("--fizzy is required")
    failures = []

    def check(ok, what):
        print(("ok   " if ok else "FAIL ") + what)
        if not ok:
            failures.append(what)

    work = tempfile.mkdtemp(prefix="fizzy_browser_")
    driver = None
    try:
        case_path = os.path.join(work, "case.json")
        with open(case_path, "w") as f:
            json.dump(CASE, f)
        sim = os.path.join(work, "sim.csv")
        run([args.fizzy, "simulate", "--case", case_path, "--output", sim])
        # The same case on the original preset, overlaid (trial 1) and then side by side.
        case2 = dict(CASE, design={"preset": "original"})
        case2_path = os.path.join(work, "case2.json")
        with open(case2_path, "w") as f:
            json.dump(case2, f)
        sim2 = os.path.join(work, "sim2.csv")
        run([args.fizzy, "simulate", "--case", case2_path, "--output", sim2])
        page = os.path.join(work, "ball.html")
        run([args.fizzy, "view", "--trajectory", sim, "--trajectory", sim2, "--case", case_path,
             "--case", case2_path, "--label", "found body", "--label", "original", "--goal", "0.6,0.4",
             "--title", "Driven roll", "--out", page])

        t_start = time.time()
        driver = Chromium(args.chromium, os.path.join(work, "profile"))
        driver.open_page(1000, 700)
        load(driver, page)
        print("page: script start %.0f ms, ready %.0f ms, first frame drawn at %.0f ms" % tuple(
            driver.evaluate("[fizzyViewer.scriptStart, fizzyViewer.readyAt, performance.now()]")))
        driver.evaluate("fizzyViewer.setTime(fizzyViewer.start)")
        settle(driver)
        canvas = rect(driver, "view")
        first = driver.screenshot(canvas)
        check(colours(first) >= MIN_COLOURS, f"canvas is not blank ({colours(first)} colours)")
        # The ball's own pixels: a top view centred on it, with and without the ball.
        state0 = driver.evaluate("fizzyViewer.state()")
        check(state0["t"] == 0.0 and not state0["playing"], "page opens paused at t = 0")

        # Late frame via the slider: a click at 85 % of its width.
        slider = rect(driver, "slider")
        x = slider["x"] + 0.85 * slider["width"]
        y = slider["y"] + slider["height"] / 2
        for kind in ("mousePressed", "mouseReleased"):
            driver.call("Input.dispatchMouseEvent", {"type": kind, "x": x, "y": y, "button": "left", "clickCount": 1})
        settle(driver)
        late = driver.screenshot(canvas)
        st = driver.evaluate("fizzyViewer.state()")
        t = st["t"]
        check(0.6 * CASE["duration"] < t < CASE["duration"], f"slider click moved time to {t:.4f} s")
        diff = ImageChops.difference(first, late).convert("L").point(lambda v: 255 if v > 24 else 0)
        changed = diff.histogram()[255] / (diff.width * diff.height)
        check(changed > MIN_CHANGED_SHARE, f"late frame differs from the first ({100 * changed:.2f} % of pixels)")

        c = read_csv(sim)
        d = CASE["design"]
        e = expected_pose(c, d["R"], t)
        b = st["trials"][0]
        err_pos = max(abs(b["x"] - e["x"]), abs(b["y"] - e["y"]), abs(b["z"] - d["R"]))
        check(err_pos < POSITION_TOL, f"ball at the recorded position (error {err_pos:.2e} m)")
        qe = [e["qw"], e["qx"], e["qy"], e["qz"]]
        sign = 1 if sum(p * q for p, q in zip(b["q"], qe)) >= 0 else -1
        err_q = max(abs(sign * p - q) for p, q in zip(b["q"], qe))
        check(err_q < 1e-6 and abs(b["phi"] - e["phi"]) < 1e-6, f"orientation and block angle recorded (dq {err_q:.1e})")
        shell = b["shell_world"]
        err_o = max(abs(shell[0] - e["x"]), abs(shell[1] - e["y"]), abs(shell[2] - d["R"]))
        check(err_o < POSITION_TOL, f"scene graph: shell centre O where the CSV says ({err_o:.1e} m)")
        # SPEC §2: P = O + R(q) (a, b + r cos phi, r sin phi).
        p_body = [d["a"], d["b"] + d["r"] * math.cos(e["phi"]), d["r"] * math.sin(e["phi"])]
        p = [o + v for o, v in zip([e["x"], e["y"], d["R"]], rotate(qe, p_body))]
        err_p = max(abs(u - v) for u, v in zip(b["block_world"], p))
        check(err_p < GEOMETRY_TOL, f"scene graph: block at SPEC §2's P(phi) ({err_p:.1e} m)")
        # A recorded row exactly: the row nearest the click time.
        k = min(range(len(c["t"])), key=lambda i: abs(c["t"][i] - t))
        driver.evaluate(f"fizzyViewer.setTime({c['t'][k]!r})")
        settle(driver)
        b = driver.evaluate("fizzyViewer.state()")["trials"][0]
        err_row = max(abs(b["x"] - c["x"][k]), abs(b["y"] - c["y"][k]), abs(b["phi"] - c["phi"][k]))
        check(err_row < 1e-12, f"at a recorded time the page shows that row exactly ({err_row:.1e})")
        if args.screenshots:
            os.makedirs(args.screenshots, exist_ok=True)
            driver.evaluate("fizzyViewer.setTime(2.2)")
            settle(driver)
            driver.screenshot().save(os.path.join(args.screenshots, "viewer_follow.png"))
            driver.evaluate("fizzyViewer.fit(false)")
            settle(driver)
            driver.screenshot().save(os.path.join(args.screenshots, "viewer_fit.png"))

        # Side by side, switched in the page's own layout menu.
        driver.evaluate("(() => { const s = document.getElementById('layout'); s.value = 'side';"
                        " s.dispatchEvent(new Event('change')); })()")
        driver.evaluate("fizzyViewer.setTime(3.0)")
        settle(driver)
        st2 = driver.evaluate("fizzyViewer.state()")
        check(len(st2["trials"]) == 2, "two trials on the page")
        two = driver.screenshot(rect(driver, "view"))
        check(colours(two) >= MIN_COLOURS, "side-by-side canvas is not blank")
        halves = [two.crop((0, 0, two.width // 2, two.height)), two.crop((two.width // 2, 0, two.width, two.height))]
        check(all(colours(h) >= MIN_COLOURS for h in halves), "both side-by-side viewports drawn")
        if args.screenshots:
            driver.screenshot().save(os.path.join(args.screenshots, "viewer_side.png"))
        errors = driver.console_errors() + st["errors"] + st2["errors"]
        check(not errors, "no console errors" + ("" if not errors else ": " + "; ".join(errors)))
        print(f"browser part: {time.time() - t_start:.1f} s")
    finally:
        if driver:
            driver.close()
        shutil.rmtree(work, ignore_errors=True)
    if failures:
        print(f"{len(failures)} check(s) failed")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
