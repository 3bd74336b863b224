"""Render an HTML page in headless Chromium and report what a reader would see go wrong.

A copy of the page gets a small script at the top of <head> that records script errors and
failed resource loads, and, once the page has loaded, writes a JSON verdict into the DOM:
the images that did not decode, the in-page links whose target does not exist, the errors.
``chromium --headless --dump-dom`` prints the DOM after the load, so no WebDriver is needed.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

_PROBE = """<script>
window.__eorinfer_errors = [];
window.addEventListener('error', function (e) {
  var t = e.target || {};
  window.__eorinfer_errors.push(t.tagName ? 'failed to load ' + t.tagName + ' ' +
    String(t.src || t.href || '').slice(0, 80) : String(e.message));
}, true);
(function () {
  var orig = console.error;
  console.error = function () {
    window.__eorinfer_errors.push(Array.prototype.join.call(arguments, ' '));
    return orig.apply(console, arguments);
  };
})();
window.addEventListener('load', function () {
  var imgs = Array.prototype.slice.call(document.images);
  var bad = imgs.filter(function (i) { return !(i.complete && i.naturalWidth > 0); })
                .map(function (i) { return i.alt || i.src.slice(0, 60); });
  var links = Array.prototype.slice.call(document.querySelectorAll('a[href^="#"]'));
  var broken = links.filter(function (a) {
    return !document.getElementById(decodeURIComponent(a.getAttribute('href').slice(1)));
  }).map(function (a) { return a.getAttribute('href'); });
  var others = Array.prototype.slice.call(document.querySelectorAll('a[href]'))
    .map(function (a) { return a.getAttribute('href'); })
    .filter(function (h) { return h.charAt(0) !== '#'; });
  var pre = document.createElement('pre');
  pre.id = 'eorinfer-browser-check';
  pre.textContent = JSON.stringify({images: imgs.length, bad_images: bad,
    links: links.length, broken_links: broken, other_links: others,
    errors: window.__eorinfer_errors});
  document.body.appendChild(pre);
});
</script>"""


def chromium() -> str:
    """Path of a Chromium binary, or skip the test saying how to get one."""
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        path = shutil.which(name)
        if path:
            return path
    pytest.skip("headless Chromium not found (apt-get install chromium; .ci/run installs it "
                "where it can)")
    raise AssertionError  # unreachable


def render(page: Path, workdir: Path) -> tuple[dict, str]:
    """Load ``page`` in headless Chromium; the verdict dict and Chromium's stderr."""
    html = page.read_text(encoding="utf-8")
    probe = workdir / f"{page.stem}.probe.html"
    probe.write_text(re.sub(r"<head>", "<head>" + _PROBE, html, count=1), encoding="utf-8")
    cmd = [chromium(), "--headless", "--disable-gpu", "--no-first-run",
           "--user-data-dir=" + str(workdir / "chromium-profile"),
           "--enable-logging=stderr", "--v=0", "--virtual-time-budget=10000",
           "--dump-dom", probe.resolve().as_uri()]
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        cmd.insert(1, "--no-sandbox")  # Chromium refuses its sandbox as root
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=180)
    m = re.search(r'<pre id="eorinfer-browser-check">(.*?)</pre>', res.stdout, re.S)
    assert m, f"no verdict from Chromium (exit {res.returncode}):\n{res.stderr[-3000:]}"
    text = m.group(1).replace("&quot;", '"').replace("&lt;", "<").replace("&gt;", ">")
    return json.loads(text.replace("&amp;", "&")), res.stderr
