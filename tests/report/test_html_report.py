"""``orderbench report --format html``: one self-contained page with the tables and figures.

Two checks: one parses the page (no browser needed) and checks every figure is embedded
and nothing is fetched from elsewhere; the other opens it in headless Chromium and checks
it loads without a console error and shows every figure (skipped where no Chromium is
installed, as on CI machines without it).
"""

from __future__ import annotations

import base64
import re
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import pytest
from report_helpers import entry, write_store

from orderbench.cli import main
from orderbench.instance_io import write_instance

#: The figures of the helper store: four benchmark figures and one solution picture.
EXPECTED_FIGURES = {"fig-profile_runtime_no-propagation", "fig-profile_cost_no-propagation",
                    "fig-gap_vs_n_no-propagation", "fig-runtime_vs_n_no-propagation",
                    "fig-solution_no-propagation"}


class _Page(HTMLParser):
    """Collects the figures, their images and every attribute that could fetch a URL."""

    def __init__(self) -> None:
        super().__init__()
        self.figures: dict[str, list[str]] = {}
        self.links: list[tuple[str, str, str]] = []
        self.headings: list[str] = []
        self._figure: str | None = None
        self._in_h2 = False

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        if tag == "figure":
            self._figure = a.get("id") or ""
            self.figures[self._figure] = []
        if tag == "img" and self._figure is not None:
            self.figures[self._figure].append(a.get("src") or "")
        if tag == "h2":
            self._in_h2 = True
        for key in ("src", "href", "data", "poster", "srcset"):
            if a.get(key):
                self.links.append((tag, key, a[key] or ""))

    def handle_endtag(self, tag: str) -> None:
        if tag == "figure":
            self._figure = None
        if tag == "h2":
            self._in_h2 = False

    def handle_data(self, data: str) -> None:
        if self._in_h2:
            self.headings.append(data)


@pytest.fixture
def html_report(tmp_path, monkeypatch, capsys) -> Path:
    """The helper store's report as HTML; its instance files exist where the run read them."""
    monkeypatch.chdir(tmp_path)
    store = write_store(tmp_path / "results")
    for name, n, seed in (("inst-a", 5, 0), ("inst-b", 9, 1)):
        write_instance(entry(name, n, seed).instance, tmp_path / f"{name}.json")
    assert main(["report", "--results", str(store), "--format", "html"]) == 0
    captured = capsys.readouterr()
    assert captured.out == ""  # the page goes to the file; the message to stderr
    assert "report.html" in captured.err
    return store / "report.html"


def test_html_report_embeds_every_figure_and_loads_nothing_from_outside(html_report):
    page = _Page()
    text = html_report.read_text(encoding="utf-8")
    page.feed(text)
    assert set(page.figures) == EXPECTED_FIGURES
    for name, sources in page.figures.items():
        assert len(sources) == 1, name
        prefix = "data:image/svg+xml;base64,"
        assert sources[0].startswith(prefix), name
        svg = base64.b64decode(sources[0][len(prefix):])
        assert b"<svg" in svg and len(svg) > 5000, name
    # Every URL-bearing attribute is an embedded image; no scripts, styles or fonts fetched.
    assert all(value.startswith("data:") for _, _, value in page.links), page.links
    assert not re.search(r"<(script|link|iframe)\b", text)
    assert not re.search(r"url\(\s*['\"]?(?!data:)", text)
    assert {"Summary per solver and problem", "Per instance", "Figures"} <= set(page.headings)


_CHECK_SCRIPT = """
<script>
window.__problems = [];
window.addEventListener('error', e => window.__problems.push('error: ' + (e.message ||
  (e.target && (e.target.src || e.target.href)))), true);
for (const level of ['error', 'warn']) {
  const original = console[level];
  console[level] = (...args) => { window.__problems.push(level + ': ' + args.join(' '));
                                  original.apply(console, args); };
}
window.addEventListener('load', () => {
  const shown = [...document.querySelectorAll('figure img')].filter(
    img => img.complete && img.naturalWidth > 0 && img.getBoundingClientRect().width > 0);
  const out = document.createElement('pre');
  out.id = 'browser-check';
  out.textContent = JSON.stringify({figures: document.querySelectorAll('figure').length,
                                    shown: shown.length, problems: window.__problems});
  document.body.appendChild(out);
});
</script>
"""


def test_html_report_in_headless_chromium(html_report, tmp_path):
    """Chromium loads the page without a console error and every figure is drawn."""
    import json

    browser = next((shutil.which(b) for b in ("chromium", "chromium-browser", "google-chrome")
                    if shutil.which(b)), None)
    if browser is None:
        pytest.skip("no Chromium on this machine (Debian: apt-get install chromium); the "
                    "browser-free check of the page still ran")
    # The checking script is added to a copy: the report itself has no script at all.
    page = tmp_path / "checked.html"
    page.write_text(html_report.read_text(encoding="utf-8").replace(
        "<head>", "<head>" + _CHECK_SCRIPT, 1), encoding="utf-8")
    result = subprocess.run(
        [browser, "--headless", "--no-sandbox", "--disable-gpu", "--enable-logging=stderr",
         "--v=0", "--virtual-time-budget=10000", f"--user-data-dir={tmp_path / 'profile'}",
         "--dump-dom", page.as_uri()],
        capture_output=True, text=True, timeout=120, check=False)
    assert result.returncode == 0, result.stderr[-2000:]
    m = re.search(r'<pre id="browser-check">(.*?)</pre>', result.stdout, re.S)
    assert m, result.stdout[-2000:]
    check = json.loads(m.group(1).replace("&quot;", '"'))
    assert check == {"figures": len(EXPECTED_FIGURES), "shown": len(EXPECTED_FIGURES),
                     "problems": []}
    console_errors = [line for line in result.stderr.splitlines()
                      if "CONSOLE" in line and ("Uncaught" in line or "rror" in line)]
    assert not console_errors
