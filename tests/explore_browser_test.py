#!/usr/bin/env python3
"""Browser test of `deepref explore`: opens explorer pages from file:// in headless
Chromium (Debian `chromium`), driven over the Chrome DevTools Protocol
(python3-websocket), clicks pixels and subpixels with real mouse events, reads the
values the page shows and compares them with `deepref inspect` for the same pixels
(and the subpixel values with `deepref flatten --subpixels`, read by oiiotool).
Also: no console errors or exceptions, no horizontal scrolling at 1280x800, the
URL fragment and arrow keys, and hostile names shown as text with no script run.
Screenshots go to --screenshots.

usage: explore_browser_test.py --deepref BIN --hostile-generator BIN --source DIR
                               --work DIR --screenshots DIR [--testdata DIR]
Exit 0 pass, 1 fail, 77 skipped (no chromium or websocket module).
"""
import base64
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import urllib.request

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from explore_support import inspect, run, script_parser, skip_without_oiiotool, subpixel_values  # noqa: E402

try:
    import websocket  # python3-websocket
except ImportError:
    print("SKIP: python3-websocket is not installed (tools/install-deps.sh installs it)")
    sys.exit(77)

WIDTH, HEIGHT = 1280, 800
failures = []
checks = [0]


def check(condition, message):
    checks[0] += 1
    if not condition:
        failures.append(message)
        print("FAIL: " + message)
    return condition


class Chromium:
    """One headless Chromium with one page, killed by its pid whatever happens."""

    def __init__(self, binary):
        self.profile = tempfile.mkdtemp(prefix="deepref-explore-chromium-")
        args = [binary, "--headless=new", "--remote-debugging-port=0", "--user-data-dir=" + self.profile,
                "--window-size=%d,%d" % (WIDTH, HEIGHT), "--no-first-run", "--no-default-browser-check",
                "--disable-gpu", "--disable-extensions", "--disable-background-networking",
                "--disable-component-update", "--disable-sync", "--remote-allow-origins=*", "about:blank"]
        if os.geteuid() == 0:
            args.insert(1, "--no-sandbox")  # Chromium refuses to run its sandbox as root
        self.log = open(os.path.join(self.profile, "chromium.log"), "w")
        self.proc = subprocess.Popen(args, stdout=self.log, stderr=subprocess.STDOUT, start_new_session=True)
        self.ws = None
        self.next_id = 0
        self.events = []
        self.errors = []
        self.dialogs = []
        self.requests = []
        try:
            self._connect()
        except BaseException:
            self.close()
            raise

    def _connect(self):
        port_file = os.path.join(self.profile, "DevToolsActivePort")
        deadline = time.time() + 30
        while not os.path.exists(port_file) or os.path.getsize(port_file) == 0:
            if self.proc.poll() is not None or time.time() > deadline:
                raise RuntimeError("chromium did not start; see " + self.log.name)
            time.sleep(0.05)
        port = int(open(port_file).read().split()[0])
        while True:
            try:
                targets = json.load(urllib.request.urlopen("http://127.0.0.1:%d/json/list" % port, timeout=5))
                pages = [t for t in targets if t.get("type") == "page"]
                if pages:
                    break
            except OSError:
                pass
            if time.time() > deadline:
                raise RuntimeError("chromium has no page target")
            time.sleep(0.05)
        self.ws = websocket.create_connection(pages[0]["webSocketDebuggerUrl"], timeout=30, suppress_origin=True)
        for domain in ("Page", "Runtime", "Log", "Network"):
            self.call(domain + ".enable")
        self.call("Emulation.setDeviceMetricsOverride",
                  {"width": WIDTH, "height": HEIGHT, "deviceScaleFactor": 1, "mobile": False})

    def _event(self, msg):
        self.events.append(msg)
        method, params = msg.get("method"), msg.get("params", {})
        if method == "Runtime.exceptionThrown":
            d = params.get("exceptionDetails", {})
            self.errors.append("exception: " + d.get("exception", {}).get("description", d.get("text", "")))
        elif method == "Log.entryAdded" and params.get("entry", {}).get("level") == "error":
            e = params["entry"]
            self.errors.append("log: %s %s" % (e.get("text"), e.get("url", "")))
        elif method == "Runtime.consoleAPICalled" and params.get("type") in ("error", "assert"):
            self.errors.append("console.%s: %s" % (params["type"], " ".join(
                str(a.get("value", a.get("description", ""))) for a in params.get("args", []))))
        elif method == "Network.requestWillBeSent":
            self.requests.append(params.get("request", {}).get("url", ""))
        elif method == "Page.javascriptDialogOpening":
            self.dialogs.append(params.get("message"))
            self.ws.send(json.dumps({"id": 0, "method": "Page.handleJavaScriptDialog", "params": {"accept": True}}))

    def call(self, method, params=None):
        self.next_id += 1
        my = self.next_id
        self.ws.send(json.dumps({"id": my, "method": method, "params": params or {}}))
        while True:
            msg = json.loads(self.ws.recv())
            if msg.get("id") == my:
                if "error" in msg:
                    raise RuntimeError("%s: %s" % (method, msg["error"]))
                return msg.get("result", {})
            if "method" in msg:
                self._event(msg)

    def wait_event(self, name, timeout=30):
        start = len(self.events)
        deadline = time.time() + timeout
        while time.time() < deadline:
            if any(e.get("method") == name for e in self.events[start:]):
                return
            self.ws.settimeout(max(0.1, deadline - time.time()))
            try:
                msg = json.loads(self.ws.recv())
            finally:
                self.ws.settimeout(30)
            if "method" in msg:
                self._event(msg)
        raise RuntimeError("no %s within %ds" % (name, timeout))

    def evaluate(self, expression):
        r = self.call("Runtime.evaluate", {"expression": expression, "returnByValue": True, "awaitPromise": True})
        if "exceptionDetails" in r:
            raise RuntimeError("evaluate failed: %s" % r["exceptionDetails"])
        return r["result"].get("value")

    def open(self, url):
        """A fresh load, even when only the fragment changes (which alone loads nothing)."""
        for target in ("about:blank", url):
            self.call("Page.navigate", {"url": target})
            self.wait_event("Page.loadEventFired")
        self.evaluate("new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")

    def click(self, x, y):
        for kind in ("mouseMoved", "mousePressed", "mouseReleased"):
            params = {"type": kind, "x": x, "y": y, "button": "left" if kind != "mouseMoved" else "none"}
            if kind != "mouseMoved":
                params["clickCount"] = 1
            self.call("Input.dispatchMouseEvent", params)

    def key(self, name, code):
        for kind in ("rawKeyDown", "keyUp"):
            self.call("Input.dispatchKeyEvent",
                      {"type": kind, "key": name, "code": name, "windowsVirtualKeyCode": code, "nativeVirtualKeyCode": code})

    def screenshot(self, path):
        data = self.call("Page.captureScreenshot", {"format": "png"})["data"]
        with open(path, "wb") as f:
            f.write(base64.b64decode(data))

    def close(self):
        try:
            if self.ws:
                self.ws.close()
        except Exception:
            pass
        if self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signal.SIGTERM)  # its own session: the browser and its helpers
                self.proc.wait(timeout=10)
            except (ProcessLookupError, subprocess.TimeoutExpired):
                try:
                    os.killpg(self.proc.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                self.proc.wait()
        self.log.close()
        shutil.rmtree(self.profile, ignore_errors=True)


# ---------- the page, read ----------

READ_PAGE = r"""(() => {
  const t = document.getElementById('px-title');
  const flat = {};
  document.querySelectorAll('#flat td[data-field]').forEach(td => { flat[td.dataset.field] = td.textContent; });
  const samples = [...document.querySelectorAll('#samples .sample')].map(c => {
    const fields = {};
    c.querySelectorAll('dd[data-field]').forEach(d => { fields[d.dataset.field] = d.textContent; });
    const extra = [...c.querySelectorAll('dd[data-field^="id-"], dd[data-field^="aov-"]')]
        .map(d => d.previousElementSibling.textContent + ' ' + d.textContent);
    const cells = [...c.querySelectorAll('.maskgrid span')].map(s => s.classList.contains('on') ? '#' : '.');
    const grid = [];
    for (let r = 0; r < 8; r++) grid.push(cells.slice(r * 8, r * 8 + 8).join(''));
    return { index: Number(c.dataset.index), fields, extra, grid,
             all: c.querySelector('.maskgrid').classList.contains('all'),
             cov: c.querySelector('.maskcap').textContent };
  });
  return { title: t.textContent, x: t.dataset.x, y: t.dataset.y, flat, samples, hash: location.hash,
           spCovering: (document.querySelector('[data-field="sp-covering"]') || {}).textContent || null,
           spValue: (document.querySelector('[data-field="sp-value"]') || {}).textContent || null,
           scrollWidth: document.documentElement.scrollWidth, innerWidth: window.innerWidth };
})()"""


def click_pixel(browser, x, y):
    r = browser.evaluate("""(() => { const b = document.getElementById('view').getBoundingClientRect();
        const R = window.DEEPREF_EXPLORE.region;
        return {left: b.left, top: b.top, w: b.width, h: b.height, x0: R.x0, y0: R.y0, W: R.width, H: R.height}; })()""")
    cx = r["left"] + (x - r["x0"] + 0.5) * r["w"] / r["W"]
    cy = r["top"] + (y - r["y0"] + 0.5) * r["h"] / r["H"]
    browser.click(cx, cy)
    return browser.evaluate(READ_PAGE)


def click_subpixel(browser, bit):
    r = browser.evaluate("""(() => { const b = document.querySelector('#subgrid button[data-bit="%d"]');
        b.scrollIntoView({block: 'center'}); const q = b.getBoundingClientRect();
        return {x: q.left + q.width / 2, y: q.top + q.height / 2}; })()""" % bit)
    browser.click(r["x"], r["y"])
    page = browser.evaluate(READ_PAGE)
    browser.evaluate("window.scrollTo(0, 0)")
    return page


def compare_pixel(what, page, ins, x, y):
    where = "%s pixel (%d,%d)" % (what, x, y)
    check(page["x"] == str(x) and page["y"] == str(y), "%s: page shows pixel (%s,%s)" % (where, page["x"], page["y"]))
    check(page["title"].endswith(": %d sample%s" % (ins["count"], "" if ins["count"] == 1 else "s")),
          "%s: title '%s' but inspect has %d samples" % (where, page["title"], ins["count"]))
    for label in ("exact", "legacy"):
        shown = [page["flat"].get("%s-%s" % (label, c)) for c in "RGBAZ"]
        check(shown == ins[label], "%s: %s flattened %s, inspect %s" % (where, label, shown, ins[label]))
    check(len(page["samples"]) == ins["count"], "%s: %d sample cards" % (where, len(page["samples"])))
    zs = [ins["samples"][s["index"]]["z"] for s in page["samples"] if s["index"] < ins["count"]]
    check(zs == sorted(zs), "%s: samples not listed front to back: %s" % (where, zs))
    by_index = {s["index"]: s for s in page["samples"]}
    for s in ins["samples"]:
        p = by_index.get(s["index"])
        if not check(p is not None, "%s: sample %d missing" % (where, s["index"])):
            continue
        tag = "%s sample %d" % (where, s["index"])
        check(p["fields"].get("depth") == s["depth"], "%s: depth '%s', inspect '%s'" % (tag, p["fields"].get("depth"), s["depth"]))
        check(p["fields"].get("rgba") == s["rgba"], "%s: RGBA '%s', inspect '%s'" % (tag, p["fields"].get("rgba"), s["rgba"]))
        check(p["extra"] == s["extra"], "%s: ids/AOVs %s, inspect %s" % (tag, p["extra"], s["extra"]))
        check(p["fields"].get("flags") == s["flags"], "%s: flags '%s', inspect '%s'" % (tag, p["fields"].get("flags"), s["flags"]))
        shown_mask = "%s, %s" % (p["fields"].get("mask"), p["cov"])
        check(shown_mask == s["mask"], "%s: mask '%s', inspect '%s'" % (tag, shown_mask, s["mask"]))
        if s["grid"]:
            check(not p["all"] and p["grid"] == s["grid"], "%s: mask grid %s, inspect %s" % (tag, p["grid"], s["grid"]))
        else:
            check(p["all"], "%s: an empty mask is not drawn as covering all" % tag)
    # each sample's share: they add up to the flattened value (the library's own consistency)
    for label, key in (("exact", "ce"), ("legacy", "cl")):
        total = [sum(float(s["fields"][key].split()[c]) for s in page["samples"]) for c in range(4)]
        want = [float(v) for v in ins[label][:4]]
        check(all(abs(a - b) <= 1e-5 * max(1.0, abs(b)) for a, b in zip(total, want)),
              "%s: %s shares sum to %s, flattened %s" % (where, label, total, want))


def compare_subpixel(what, page, ins, sub, x, y, bit):
    sx, sy = bit % 8, bit // 8
    where = "%s pixel (%d,%d) subpixel (%d,%d)" % (what, x, y, sx, sy)
    covering = [s["index"] for s in ins["samples"] if not s["grid"] or s["grid"][7 - sy][sx] == "#"]
    want = "covered by no sample" if not covering else "covered by sample%s %s" % (
        "" if len(covering) == 1 else "s", ", ".join(str(i) for i in covering))
    check(page["spCovering"] == want, "%s: '%s', expected '%s'" % (where, page["spCovering"], want))
    m = re.match(r"^R (\S+)  G (\S+)  B (\S+)  A (\S+)  Z (\S+)$", page["spValue"] or "")
    expected = sub.get((8 * x + sx, 8 * y + 7 - sy))
    if check(m is not None and expected is not None, "%s: value '%s'" % (where, page["spValue"])):
        shown = [float(v) for v in m.groups()]
        ok = all((a == b) or abs(a - b) <= 2e-9 + 1e-7 * abs(b) for a, b in zip(shown, expected))
        check(ok, "%s: page %s, flatten --subpixels %s" % (where, shown, expected))


def page_checks(browser, name, shots):
    check(not browser.errors, "%s: console errors: %s" % (name, browser.errors))
    browser.errors.clear()
    # offline: the page loads nothing but its own files beside it
    foreign = [u for u in browser.requests if not u.startswith("file://") and u != "about:blank"]
    check(not foreign, "%s: requests beyond file://: %s" % (name, foreign))
    browser.requests.clear()
    check(not browser.dialogs, "%s: dialogs opened: %s" % (name, browser.dialogs))
    page = browser.evaluate(READ_PAGE)
    check(page["innerWidth"] == WIDTH, "%s: window is %d wide, not %d" % (name, page["innerWidth"], WIDTH))
    check(page["scrollWidth"] <= WIDTH, "%s: scrolls horizontally (%d > %d)" % (name, page["scrollWidth"], WIDTH))
    browser.screenshot(os.path.join(shots, name + ".png"))


def explore(deepref, out, inputs, extra=()):
    """Runs explore in the inputs' folder with relative names, as a person would."""
    work = os.path.dirname(out)
    run([deepref, "explore", *[os.path.relpath(p, work) for p in inputs], *extra, "-o", out], cwd=work)
    return "file://" + os.path.abspath(os.path.join(out, "index.html"))


def main():
    ap = script_parser()
    ap.add_argument("--hostile-generator", required=True)
    ap.add_argument("--screenshots", required=True)
    ap.add_argument("--chromium", default=shutil.which("chromium") or "")
    ap.add_argument("--testdata", default="", help="../shared/testdata, for a real file (optional)")
    a = ap.parse_args()
    if not a.chromium:
        print("SKIP: chromium is not installed (tools/install-deps.sh installs it)")
        return 77
    if skip_without_oiiotool():
        return 77
    started = time.time()
    shutil.rmtree(a.work, ignore_errors=True)
    os.makedirs(a.work)
    os.makedirs(a.screenshots, exist_ok=True)
    d, w = a.deepref, a.work
    # inputs: the contract's overlap cases, a merged holdout, a rendered demo crop, hostile names
    cases = os.path.join(w, "cases")
    run([d, "testcase", "--all", cases])
    A, B = os.path.join(cases, "overlapA.deep.exr"), os.path.join(cases, "overlapB.deep.exr")
    held = os.path.join(w, "held.exr")
    run([d, "holdout", B, "--by", os.path.join(cases, "matteleft.deep.exr"), "-o", held])
    demo = os.path.join(w, "demo.exr")
    run([d, "render", os.path.join(a.source, "scenes", "demo.json"), "--resolution", "64x36", "--threads", "2",
         "-o", demo], cwd=w)
    hostile = os.path.join(w, "hostile.exr")
    run([a.hostile_generator, hostile])

    # the command line: the size guard and --crop
    large = os.path.join(w, "large.exr")
    run([a.hostile_generator, "--large", large])
    for extra, status, words in ((["--crop", "0,0,200,199"], 1, "201000 samples, more than the 200000"),
                                 ([], 1, "90000 pixels, more than the 65536"),
                                 (["--crop", "0,0,9"], 2, "--crop wants X0,Y0,X1,Y1"),
                                 (["--crop", "5,0,4,9"], 2, "X0 must be <= X1")):
        r = subprocess.run([d, "explore", large, *extra, "-o", os.path.join(w, "refused")], capture_output=True, text=True)
        check(r.returncode == status and words in r.stderr and "--crop" in r.stderr,
              "explore %s: exit %d, stderr '%s'" % (extra, r.returncode, r.stderr.strip()))
        check(not os.path.exists(os.path.join(w, "refused", "index.html")), "explore %s left a page behind" % extra)
    run([d, "explore", large, "--crop", "0,0,9,9", "-o", os.path.join(w, "cropped")])
    check(os.path.exists(os.path.join(w, "cropped", "data.js")), "explore --crop 0,0,9,9 wrote no page")

    browser = Chromium(a.chromium)
    try:
        # 1. overlap A and B and the merged holdout in one page (three tabs, a difference view)
        url = explore(d, os.path.join(w, "cases_page"), [A, B, held])
        browser.open(url)
        page_checks(browser, "cases_load", a.screenshots)
        # the error collection itself works: a console error and an uncaught exception are seen
        browser.evaluate("console.error('deepref-probe'); setTimeout(() => { throw new Error('deepref-probe'); }, 0)")
        browser.evaluate("new Promise(r => setTimeout(r, 50))")
        check(len([e for e in browser.errors if "deepref-probe" in e]) == 2, "probe errors not seen: %s" % browser.errors)
        browser.errors.clear()
        for f, path in enumerate([A, B, held]):
            browser.open(url + "#file=%d" % f)
            sub = subpixel_values(d, path, w)
            for (x, y) in [(0, 0), (3, 2), (1, 3)]:
                ins = inspect(d, path, x, y)
                compare_pixel(os.path.basename(path), click_pixel(browser, x, y), ins, x, y)
            for bit in (0, 3, 4, 63):
                compare_subpixel(os.path.basename(path), click_subpixel(browser, bit), ins, sub, x, y, bit)
            page_checks(browser, "cases_file%d" % f, a.screenshots)
        # hovering shows a pixel without selecting it; leaving the image shows the selection again
        r = browser.evaluate("""(() => { const b = document.getElementById('view').getBoundingClientRect();
            return {x: b.left + b.width * 3.5 / 4, y: b.top + b.height * 0.5 / 4}; })()""")
        browser.call("Input.dispatchMouseEvent", {"type": "mouseMoved", "x": r["x"], "y": r["y"]})
        page = browser.evaluate(READ_PAGE)
        check((page["x"], page["y"]) == ("3", "0"), "hover: shows (%s,%s), expected (3,0)" % (page["x"], page["y"]))
        check("x=1&y=3" in page["hash"], "hover changed the selection: %s" % page["hash"])
        compare_pixel("held (hover)", page, inspect(d, held, 3, 0), 3, 0)
        browser.call("Input.dispatchMouseEvent", {"type": "mouseMoved", "x": WIDTH - 5, "y": HEIGHT - 5})
        page = browser.evaluate(READ_PAGE)
        check((page["x"], page["y"]) == ("1", "3"), "after hover: shows (%s,%s), expected (1,3)" % (page["x"], page["y"]))
        # keyboard: from (1,3) right to (2,3), up to (2,2); the fragment keeps it
        browser.key("ArrowRight", 39)
        browser.key("ArrowUp", 38)
        page = browser.evaluate(READ_PAGE)
        check((page["x"], page["y"]) == ("2", "2"), "arrow keys: at (%s,%s), expected (2,2)" % (page["x"], page["y"]))
        check("x=2&y=2" in page["hash"], "fragment '%s' does not keep the pixel" % page["hash"])
        compare_pixel("held (keyboard)", page, inspect(d, held, 2, 2), 2, 2)
        browser.open(url + "#file=1&view=diff&other=0&x=3&y=1")
        page = browser.evaluate(READ_PAGE)
        check((page["x"], page["y"]) == ("3", "1"), "fragment: opened at (%s,%s), expected (3,1)" % (page["x"], page["y"]))
        insB, insA = inspect(d, B, 3, 1), inspect(d, A, 3, 1)
        compare_pixel("overlapB (fragment)", page, insB, 3, 1)
        shown = [float(page["flat"].get("diff-" + c, "nan")) for c in "RGBA"]
        want = [float(b) - float(a) for a, b in zip(insA["exact"][:4], insB["exact"][:4])]
        check(all(abs(s - t) <= 1e-6 for s, t in zip(shown, want)), "difference view: %s, inspect gives %s" % (shown, want))
        page_checks(browser, "cases_diff", a.screenshots)

        # 2. the rendered demo crop: the pixels with the most samples, and others
        crop = (16, 6, 47, 29)
        url = explore(d, os.path.join(w, "demo_page"), [demo], ["--crop", ",".join(map(str, crop))])
        browser.open(url)
        page_checks(browser, "demo_load", a.screenshots)
        counts = {}
        for y in range(crop[1], crop[3] + 1, 3):
            for x in range(crop[0], crop[2] + 1, 3):
                counts[(x, y)] = inspect(d, demo, x, y)["count"]
        busiest = sorted(counts, key=lambda p: (-counts[p], p))[:4]
        sub = subpixel_values(d, demo, w)
        for (x, y) in busiest + [crop[:2], crop[2:]]:
            ins = inspect(d, demo, x, y)
            compare_pixel("demo", click_pixel(browser, x, y), ins, x, y)
        x, y = busiest[0]
        click_pixel(browser, x, y)
        ins = inspect(d, demo, x, y)
        for bit in (0, 27, 36, 63):
            compare_subpixel("demo", click_subpixel(browser, bit), ins, sub, x, y, bit)
        page_checks(browser, "demo_pixel", a.screenshots)
        for view in ("legacy", "subpixel", "heat"):
            browser.open(url + "#view=%s&x=%d&y=%d" % (view, x, y))
            page_checks(browser, "demo_" + view, a.screenshots)

        # 2b. a real file with an offset data window, when the shared test data is there
        balls = os.path.join(a.testdata, "openexr-images", "v2", "LowResLeftView", "Balls.exr") if a.testdata else ""
        if balls and os.path.exists(balls):
            crop = (500, 180, 579, 239)
            url = explore(d, os.path.join(w, "balls_page"), [balls], ["--crop", ",".join(map(str, crop))])
            browser.open(url)
            for (x, y) in [(500, 180), (579, 239), (540, 200), (523, 211), (560, 230)]:
                compare_pixel("Balls", click_pixel(browser, x, y), inspect(d, balls, x, y), x, y)
            page_checks(browser, "balls", a.screenshots)
        else:
            print("note: no shared test data (Balls.exr); the real-file check is skipped")

        # 3. hostile names are text: nothing injected runs or becomes an element
        url = explore(d, os.path.join(w, "hostile_page"), [hostile])
        browser.open(url)
        page = click_pixel(browser, 0, 0)
        compare_pixel("hostile", page, inspect(d, hostile, 0, 0), 0, 0)
        facts = browser.evaluate("""(() => ({
            pwned: typeof window.__pwned, images: document.images.length,
            scripts: [...document.scripts].map(s => s.getAttribute('src')),
            bold: document.querySelectorAll('#inspector b, #file-body b, #file-body i').length,
            info: [...document.querySelectorAll('#file-body dt, #file-body dd')].map(e => e.textContent) }))()""")
        check(facts["pwned"] == "undefined", "hostile: injected script ran (window.__pwned is %s)" % facts["pwned"])
        check(facts["images"] == 0, "hostile: %d <img> elements appeared" % facts["images"])
        check(facts["scripts"] == ["data.js", "explorer.js"], "hostile: scripts %s" % facts["scripts"])
        check(facts["bold"] == 0, "hostile: markup from names became elements")
        check("note<script>window.__pwned=4</script>" in facts["info"] and
              "value \"with\" 'quotes' & </dd><i>tags</i>" in facts["info"],
              "hostile: the attribute is not shown as text: %s" % facts["info"])
        check(any("<script>window.__pwned=1</script>" in e for s in page["samples"] for e in s["extra"]),
              "hostile: id-manifest name not shown as text")
        page_checks(browser, "hostile", a.screenshots)
    finally:
        browser.close()
    print("explore browser test: %d checks, %d failures, %.1f s; screenshots in %s" % (
        checks[0], len(failures), time.time() - started, a.screenshots))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
