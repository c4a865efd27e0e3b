#!/usr/bin/env python3
"""Proves that the page `capwatch replay --html` writes renders in a real browser: headless
Chromium opens it at the first stop through the page's own URL fragment (#stop), and the test
checks the page said it was ready with no script error, the 3-D canvas is not blank, and the
deciding pair's highlight colour and the red STOP marker are in the screenshot's pixels.

usage: test_view_browser.py CAPWATCH SOURCE_DIR WORK_DIR. Exit 77 (skipped) when chromium or
python3-pil is missing."""
import os
import re
import shutil
import subprocess
import sys

SKIP = 77


def main():
    capwatch, root, work = sys.argv[1:4]
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if not chromium:
        print("SKIP: chromium is not installed (Debian package chromium)")
        return SKIP
    try:
        from PIL import Image
    except ImportError:
        print("SKIP: python3-pil is not installed")
        return SKIP
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    page = os.path.join(work, "collide_s5.html")
    subprocess.run([capwatch, "replay", "--cell", os.path.join(root, "data/cells/two_irb120.ini"),
                    "--trajectory", os.path.join(root, "data/trajectories/collide_s5.csv"),
                    "--backend", "paper", "--html", page], check=True, stdout=subprocess.DEVNULL)
    shot = os.path.join(work, "stop.png")
    # --use-gl=swiftshader --enable-unsafe-swiftshader: WebGL in software, with no GPU.
    cmd = [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--use-gl=swiftshader",
           "--enable-unsafe-swiftshader", "--hide-scrollbars", "--window-size=1280,800",
           "--virtual-time-budget=2000", "--user-data-dir=" + os.path.join(work, "profile"),
           "--screenshot=" + shot, "--dump-dom", "file://" + os.path.abspath(page) + "#stop"]
    # A hang guard, not a timing check: on a loaded machine the browser's start-up can stall, so
    # one stalled start is retried once.
    for attempt in (1, 2):
        try:
            dom = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                                 timeout=50, check=True).stdout.decode()
            break
        except subprocess.TimeoutExpired:
            if attempt == 2:
                raise
            print("chromium did not finish within 50 s; retrying once")
    failures = []
    root_tag = re.search(r"<html[^>]*>", dom)
    root_tag = root_tag.group(0) if root_tag else ""
    if 'data-capwatch="ready"' not in root_tag:
        failures.append("the page did not say it was ready: " + root_tag)
    if 'data-capwatch-errors="0"' not in root_tag:
        errors = re.search(r'<pre id="errors"[^>]*>(.*?)</pre>', dom, re.S)
        failures.append("script errors: " + (errors.group(1) if errors else root_tag))
    if 'data-capwatch-verdict="stop"' not in root_tag:
        failures.append("#stop did not land on a STOP cycle: " + root_tag)

    img = Image.open(shot).convert("RGB")
    w, h = img.size
    px = img.load()
    magenta = red = 0
    colours = set()
    # The 3-D view is the upper part; its middle third holds the robots.
    for y in range(0, h, 2):
        for x in range(0, w, 2):
            r, g, b = px[x, y]
            if r >= 235 and g <= 30 and b >= 235:
                magenta += 1
            if r >= 250 and g <= 8 and b <= 8:
                red += 1
            if h * 0.2 < y < h * 0.8 and w * 0.3 < x < w * 0.7:
                colours.add((r >> 3, g >> 3, b >> 3))
    if len(colours) < 20:
        failures.append("the 3-D canvas looks blank (%d colours)" % len(colours))
    if magenta < 200:
        failures.append("the deciding pair's highlight (#ff00ff) is missing (%d pixels)" % magenta)
    if red < 200:
        failures.append("the STOP marker (#ff0000) is missing (%d pixels)" % red)
    print("ready=%s magenta=%d red=%d colours=%d" % ('data-capwatch="ready"' in root_tag, magenta,
                                                     red, len(colours)))
    for f in failures:
        print("FAIL: " + f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
