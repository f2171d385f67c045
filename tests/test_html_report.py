"""``caftrack report`` writes index.html (caftrack.bench.html_report): self-contained, with the
sections the issue lists, and every image of it loads in a real headless Chromium.

The run behind it is real and small: ``caftrack bench`` with ``caf[particles.num_particles=200]`` and
``opencv-kcf`` on the first 30 frames of the bundled CarDark clip.
"""

from __future__ import annotations

import functools
import http.server
import json
import os
import re
import shutil
import subprocess
import threading
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from caftrack.cli import main

ROOT = Path(__file__).resolve().parents[1]
CLIP = ROOT / "data" / "clips" / "CarDark-100"
FRAMES = 30


class _Page(HTMLParser):
    """Tags and attributes of a page, and the text of its headings and bold cells."""

    def __init__(self):
        super().__init__()
        self.tags: list[tuple[str, dict]] = []
        self.headings: list[str] = []
        self._h = None

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))
        if tag in ("h1", "h2"):
            self._h = []

    def handle_endtag(self, tag):
        if tag in ("h1", "h2") and self._h is not None:
            self.headings.append("".join(self._h).strip())
            self._h = None

    def handle_data(self, data):
        if self._h is not None:
            self._h.append(data)

    def srcs(self) -> list[str]:
        return [a["src"] for t, a in self.tags if t == "img"]


@pytest.fixture(scope="module")
def report_dir(tmp_path_factory) -> Path:
    base = tmp_path_factory.mktemp("html")
    seqs = base / "clips" / "CarDark-30"
    (seqs / "img").mkdir(parents=True)
    for i in range(1, FRAMES + 1):
        os.symlink(CLIP / "img" / f"{i:04d}.jpg", seqs / "img" / f"{i:04d}.jpg")
    lines = (CLIP / "groundtruth_rect.txt").read_text().splitlines()[:FRAMES]
    (seqs / "groundtruth_rect.txt").write_text("\n".join(lines) + "\n")
    runs, out = base / "runs", base / "report"
    flags = base / "attributes.tsv"  # CarDark's OTB flags: illumination variation, background clutter
    flags.write_text("sequence\tIV\tOPR\tSV\tOCC\tDEF\tMB\tFM\tIPR\tOV\tBC\tLR\nCarDark-30\t1\t0\t0\t0\t0\t0\t0\t0\t0\t1\t0\n")
    assert main(["bench", "--root", str(seqs.parent), "--subset", "CarDark-30", "--trackers",
                 "caf[particles.num_particles=200],opencv-kcf", "--out", str(runs), "--no-progress",
                 "--attributes", str(flags)]) == 0
    assert main(["report", str(runs), "--out", str(out)]) == 0
    return out


def test_index_html_is_self_contained_with_every_section(report_dir):
    page = (report_dir / "index.html").read_text(encoding="utf-8")
    p = _Page()
    p.feed(page)
    # no script, no stylesheet or font from elsewhere, no absolute URL anywhere
    assert not any(t in ("script", "link", "iframe") for t, _ in p.tags)
    urls = [v for _, a in p.tags for k, v in a.items() if k in ("src", "href")]
    assert urls and all(not re.match(r"^[a-z]+:|^/", u) for u in urls), urls
    for u in urls:
        assert (report_dir / u).is_file(), u
    for h in ("Success and precision (Figs. 4-5)", "Table 1. Precision (at 20 px)", "Table 2. Success rate (AUC)",
              "Speed and seeds", "Per attribute", "Per sequence", "Fusion weights of the CAF trackers (Fig. 7)"):
        assert h in p.headings, h
    srcs = p.srcs()
    assert "plots/success_Overall.png" in srcs and "plots/precision_Overall.png" in srcs
    assert "plots/success_IV.png" in srcs and "plots/precision_BC.png" in srcs  # CarDark: IV, BC
    assert "thumbs/CarDark-30_first.jpg" in srcs and "thumbs/CarDark-30_last.jpg" in srcs
    assert "fusion/caf[particles.num_particles=200]_CarDark-30.png" in srcs
    # Tables 1-2: score/rank cells, the best of each scored row bold (Overall, IV, BC here)
    table1 = page.split("Table 1.")[1].split("Table 2.")[0]
    table2 = page.split("Table 2.")[1].split("Speed and seeds")[0]
    for table in (table1, table2):
        row_with_bold_best = (r"<tr><td class=\"l\">[^<]*(?:<abbr[^>]*>\w+</abbr>)?[^<]*\(1\)</td>"
                              r"(?:<td>.*?</td>)*?<td><strong>\d\.\d{3}/1</strong></td>")
        assert len(re.findall(row_with_bold_best, table)) == 3
    assert re.search(r"<td>\d\.\d{3}/2</td>", table2)  # the two trackers' AUCs differ
    # frames/s of both run trackers
    speed = page.split("Speed and seeds")[1].split("Per attribute")[0]
    for name in ("caf[particles.num_particles=200]", "opencv-kcf"):
        fps = re.search(re.escape(name) + r"</td><td>([\d.]+)</td>", speed)
        assert fps and float(fps.group(1)) > 0, name


def test_a_report_without_plots_does_not_show_an_earlier_reports_plots(report_dir, tmp_path):
    """Rewriting the same --out with --no-plots: the old PNGs stay on disk but the page says none
    were drawn, and the fusion plot is drawn anew (not an earlier run's file)."""
    out = tmp_path / "report"
    shutil.copytree(report_dir, out)
    fusion = out / "fusion" / "caf[particles.num_particles=200]_CarDark-30.png"
    fusion.write_bytes(b"stale")
    runs = report_dir.parent / "runs"
    assert main(["report", str(runs), "--out", str(out), "--no-plots"]) == 0
    page = (out / "index.html").read_text(encoding="utf-8")
    p = _Page()
    p.feed(page)
    assert (out / "plots" / "success_Overall.png").is_file()
    assert not [s for s in p.srcs() if s.startswith("plots/")]
    assert "Plots not drawn (--no-plots)." in page
    assert fusion.read_bytes()[:4] == b"\x89PNG"


def test_thumbnail_draws_scaled_boxes(tmp_path):
    import cv2

    from caftrack.bench.html_report import THUMB_WIDTH, _thumbnail

    frame = np.full((240, 640, 3), 90, np.uint8)  # scaled by 0.5 to THUMB_WIDTH = 320
    _thumbnail(frame, [((40, 40, 100, 60), (255, 0, 0), 2), ((400, 100, 80, 80), (0, 200, 0), 2),
                       ((float("nan"), 0, 10, 10), (0, 0, 255), 2)], tmp_path / "t.jpg")
    img = cv2.imread(str(tmp_path / "t.jpg")).astype(int)
    assert img.shape == (120, THUMB_WIDTH, 3)
    assert img[20, 20:70, 2].mean() > 200 and img[20, 20:70, 1].mean() < 60  # red top edge of box 1 (BGR)
    assert img[50:90, 200, 1].mean() > 160 and img[50:90, 200, 2].mean() < 60  # green left edge of box 2
    assert abs(img[60, 150] - 90).max() < 12  # untouched background (the NaN box is not drawn)


def test_last_frame_thumbnail_shows_the_final_boxes(report_dir):
    import cv2

    from caftrack.io.results import read_boxes

    img = cv2.imread(str(report_dir / "thumbs" / "CarDark-30_last.jpg")).astype(float)
    plain = cv2.imread(str(CLIP / "img" / f"{FRAMES:04d}.jpg")).astype(float)  # 320 px wide: scale 1
    assert img.shape == plain.shape
    diff = np.abs(img - plain).max(axis=2)
    runs = report_dir.parent / "runs"
    for tracker in ("caf[particles.num_particles=200]", "opencv-kcf"):
        x, y, w, h = np.round(read_boxes(runs / tracker / "CarDark-30.txt")[-1]).astype(int)
        outline = np.concatenate([diff[y, x:x + w], diff[y + h, x:x + w], diff[y:y + h, x], diff[y:y + h, x + w]])
        assert np.median(outline) > 40, tracker  # a box is drawn where the tracker ended
    assert np.median(diff[:40, :100]) < 10  # the rest of the frame is the frame


def _chromium() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    pytest.skip("no chromium on this machine (Debian: apt-get install chromium; .ci/run installs it)")


def _run_chromium(tmp_path, *args, timeout=90) -> subprocess.CompletedProcess:
    profile = tmp_path / f"profile-{len(list(tmp_path.glob('profile-*')))}"
    cmd = [_chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
           "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run",
           "--disable-extensions", "--hide-scrollbars", f"--user-data-dir={profile}", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)


_HARNESS = """<!DOCTYPE html><html><body><pre id="result">pending</pre>
<iframe id="page" src="report/index.html" width="1280" height="900"></iframe>
<script>
document.getElementById("page").addEventListener("load", function () {
  var doc = this.contentDocument, imgs = Array.prototype.slice.call(doc.images);
  var out = {title: doc.title, total: imgs.length,
             loaded: imgs.filter(function (i) { return i.complete && i.naturalWidth > 0; }).length,
             broken: imgs.filter(function (i) { return !(i.complete && i.naturalWidth > 0); })
                         .map(function (i) { return i.getAttribute("src"); }),
             sizes: imgs.map(function (i) { return [i.getAttribute("src"), i.naturalWidth, i.naturalHeight]; })};
  document.getElementById("result").textContent = JSON.stringify(out);
});
</script></body></html>
"""


@pytest.mark.slow
def test_headless_chromium_loads_every_image(report_dir, tmp_path):
    _chromium()
    site = tmp_path / "site"
    site.mkdir()
    shutil.copytree(report_dir, site / "report")
    (site / "harness.html").write_text(_HARNESS)
    class Quiet(http.server.SimpleHTTPRequestHandler):
        def log_message(self, *args):
            pass

    handler = functools.partial(Quiet, directory=str(site))
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=httpd.serve_forever, daemon=True).start()
    base = f"http://127.0.0.1:{httpd.server_address[1]}"
    try:
        p = _run_chromium(tmp_path, "--virtual-time-budget=15000", "--dump-dom", f"{base}/harness.html")
        m = re.search(r'<pre id="result">(.*?)</pre>', p.stdout, re.S)
        assert m and m.group(1) != "pending", p.stdout[-2000:] + p.stderr[-2000:]
        res = json.loads(m.group(1).replace("&quot;", '"').replace("&amp;", "&"))
        p2 = _Page()
        p2.feed((report_dir / "index.html").read_text(encoding="utf-8"))
        assert res["title"] == "OTB one-pass evaluation"
        assert res["total"] == len(p2.srcs()) == 9  # 2 overall + 4 attribute plots, 2 thumbnails, 1 fusion plot
        assert res["broken"] == [] and res["loaded"] == res["total"], res["broken"]
        assert all(w > 100 and h > 50 for _, w, h in res["sizes"]), res["sizes"]

        shot = tmp_path / "shot.png"
        p = _run_chromium(tmp_path, "--window-size=1280,2400", f"--screenshot={shot}", f"{base}/report/index.html")
        assert shot.is_file(), p.stderr[-2000:]
    finally:
        httpd.shutdown()
    from PIL import Image

    im = np.asarray(Image.open(shot).convert("RGB"), dtype=float)
    assert im.shape[:2] == (2400, 1280)
    # the plots' coloured curves are on the screenshot: many saturated pixels, not a blank page
    sat = im.max(axis=2) - im.min(axis=2)
    assert (sat > 80).sum() > 2000, (sat > 80).sum()
