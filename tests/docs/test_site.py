"""The documentation site builds without a warning, and a browser shows its equations rendered by MathJax."""

import functools
import re
import threading
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer

import numpy as np
import pytest
from helpers import chromium, needs_chromium

# The pages shot, and a window tall enough to hold RiseController's equations below RiseGains.
PAGES = {"home": "index.html", "RiseController": "reference/api/rise_arm.control.rise.html"}
WINDOW = (1200, 3200)
# Virtual time Chromium gives the page before it dumps or shoots: MathJax typesets in it [ms].
BUDGET_MS = 15000


@pytest.mark.docs
def test_site_builds_without_warnings(site):
    """sphinx-build -W (every warning an error) exits 0, and writes the pages and MathJax itself."""
    assert site.returncode == 0, f"sphinx-build failed after {site.seconds:.0f} s:\n{site.output[-6000:]}"
    for page in ("index.html", "tutorial.html", "reference/api.html", "reference/config.html", "reference/cli.html"):
        assert (site.html / page).is_file(), page
    assert (site.html / "_static" / "mathjax" / "tex-chtml.js").is_file()


@pytest.mark.docs
def test_pages_load_nothing_from_the_network(site):
    """No page of the site asks for a script or a style sheet from another host (no CDN is reachable)."""
    for page in site.html.rglob("*.html"):
        text = page.read_text(encoding="utf-8")
        remote = re.findall(r'<(?:script|link)[^>]+(?:src|href)="(?:https?:)?//[^"]+"', text)
        assert not remote, f"{page.relative_to(site.html)} loads {remote}"


@pytest.fixture(scope="module")
def server(site):
    """The built site served on a free local port, as a reader's browser would get it."""
    handler = functools.partial(_QuietHandler, directory=str(site.html))
    httpd = ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{httpd.server_address[1]}"
    httpd.shutdown()
    httpd.server_close()


class _QuietHandler(SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


@pytest.fixture(scope="module")
def rendered(site, server, tmp_path_factory):
    """Each page of PAGES as Chromium has it once MathJax ran: ``(DOM, screenshot RGB array, screenshot path)``."""
    from PIL import Image

    folder = tmp_path_factory.mktemp("shots")
    result = {}
    for name, page in PAGES.items():
        url = f"{server}/{page}"
        dom = chromium(f"--virtual-time-budget={BUDGET_MS}", "--dump-dom", url)
        shot = folder / f"{name}.png"
        chromium(
            f"--virtual-time-budget={BUDGET_MS}", f"--window-size={WINDOW[0]},{WINDOW[1]}", f"--screenshot={shot}", url
        )
        result[name] = (dom, np.asarray(Image.open(shot).convert("RGB")).astype(int), shot)
    return result


def _math_spans(html: str) -> list[str]:
    """The contents of the math elements Sphinx writes (inline and display)."""
    return re.findall(r'<(?:span|div) class="math notranslate nohighlight">(.*?)</(?:span|div)>', html, re.S)


@needs_chromium
@pytest.mark.docs
@pytest.mark.browser
@pytest.mark.parametrize("name", sorted(PAGES))
def test_browser_shows_the_equations_rendered(site, rendered, name):
    """Every equation of the page is typeset by MathJax (none left as TeX, no error), and the shot is not blank."""
    source = (site.html / PAGES[name]).read_text(encoding="utf-8")
    dom, image, shot = rendered[name]
    written = len(_math_spans(source))
    assert written >= 1, f"{PAGES[name]} has no equation to render"
    assert dom.count("<mjx-container") >= written, f"MathJax typeset fewer than the {written} equations"
    assert "<mjx-merror" not in dom, "MathJax reported a TeX error"
    assert not [s for s in _math_spans(dom) if s.lstrip().startswith(("\\(", "\\["))], "TeX left unrendered"
    assert image.shape == (WINDOW[1], WINDOW[0], 3)
    ink = (image.min(axis=2) < 128).mean()
    assert ink > 0.005, f"{shot} is blank: {100 * ink:.2f} % of its pixels are dark"


@needs_chromium
@pytest.mark.docs
@pytest.mark.browser
def test_browser_renders_rise_controllers_own_equations(rendered):
    """The description of RiseController itself holds typeset equations (its eqs. (11), (12) and (14))."""
    dom = rendered["RiseController"][0]
    start = dom.index('id="rise_arm.control.rise.RiseController"')
    end = dom.find('<dl class="py class">', start)
    own = dom[start : end if end > 0 else len(dom)]
    assert own.count("<mjx-container") >= 2
