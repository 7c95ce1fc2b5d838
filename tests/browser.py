"""Headless Chromium (Debian's chromium + chromedriver, driven by selenium) for report tests.

The tests install nothing: they skip, naming what is missing, when the browser, its
driver or selenium is absent (``.ci/run`` installs Debian's ``chromium`` and
``chromium-driver`` where they are missing, and selenium comes with the test extra).
"""

from __future__ import annotations

import re
import shutil
import tempfile
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import pytest

CHROMIUM = "/usr/bin/chromium"
CHROMEDRIVER = "/usr/bin/chromedriver"
#: Flags for a browser that talks to nothing outside this machine.
FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-dev-shm-usage",
)
#: Words that mean a value was lost on its way into the page.
LOST_VALUE = re.compile(r"\b(nan|NaN|None|undefined|null)\b")

#: What the page measures about itself (run by the test, never part of the report).
_MEASURE = """
const body = document.body;
const bodyRight = body.getBoundingClientRect().right;
const wide = [];
for (const t of document.querySelectorAll('table')) {
  const r = t.getBoundingClientRect();
  if (r.right > bodyRight + 0.5 || t.scrollWidth > t.clientWidth + 0.5) {
    const h = t.closest('div') && t.closest('div').previousElementSibling;
    wide.push((h ? h.textContent : '?') + ' (' + Math.round(r.width) + ' px)');
  }
}
const broken = [];
for (const img of document.images) {
  if (!img.complete || img.naturalWidth === 0) broken.push(img.alt || img.src.slice(0, 40));
}
return {
  viewport: window.innerWidth,
  pageWidth: document.documentElement.scrollWidth,
  bodyOverflow: body.scrollWidth > body.clientWidth + 0.5
    || document.documentElement.scrollWidth > window.innerWidth + 0.5,
  wide: wide,
  broken: broken,
  text: body.innerText,
};
"""


@dataclass(frozen=True)
class PageCheck:
    """What a rendered page showed: its widths [px], the wide tables, the broken images."""

    viewport: int
    page_width: int
    body_overflow: bool
    wide_tables: list[str]
    broken_images: list[str]
    text: str

    def problems(self) -> list[str]:
        """Every reason the page fails (empty: it passes)."""
        out = []
        if self.body_overflow:
            out.append(f"body overflows: page {self.page_width} px in a {self.viewport} px window")
        out += [f"table wider than the body: {t}" for t in self.wide_tables]
        out += [f"broken image: {i}" for i in self.broken_images]
        for m in LOST_VALUE.finditer(self.text):
            around = self.text[max(0, m.start() - 40) : m.end() + 40]
            out.append(f"lost value {m.group(0)!r} in the text: ...{around!r}...")
        return out


def require_browser() -> None:
    """Skip (with the reason) when Chromium, its driver or selenium is missing."""
    for path, package in ((CHROMIUM, "chromium"), (CHROMEDRIVER, "chromium-driver")):
        if not Path(path).exists() and shutil.which(Path(path).name) is None:
            pytest.skip(f"{path} absent: apt-get install -y {package} (.ci/run does)")
    pytest.importorskip("selenium", reason="selenium absent: pip install -e '.[test]'")


@contextmanager
def browser(width: int = 1280, height: int = 900):
    """A headless Chromium with a fresh profile, its window ``width`` x ``height`` [px]."""
    require_browser()
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    with tempfile.TemporaryDirectory(prefix="piezoid-chromium-") as profile:
        opts = Options()
        opts.binary_location = shutil.which("chromium") or CHROMIUM
        for flag in FLAGS:
            opts.add_argument(flag)
        opts.add_argument(f"--user-data-dir={profile}")
        opts.add_argument(f"--window-size={width},{height}")
        service = Service(shutil.which("chromedriver") or CHROMEDRIVER)
        driver = webdriver.Chrome(service=service, options=opts)
        try:
            yield driver
        finally:
            driver.quit()


def check_page(path: Path, *, width: int = 1280, print_media: bool = False) -> PageCheck:
    """Open ``path`` at ``width`` px (with ``print_media``: as the print stylesheet lays it
    out) and measure it."""
    with browser(width) as driver:
        if print_media:
            driver.execute_cdp_cmd("Emulation.setEmulatedMedia", {"media": "print"})
        driver.get(Path(path).resolve().as_uri())
        m = driver.execute_script(_MEASURE)
    return PageCheck(
        int(m["viewport"]),
        int(m["pageWidth"]),
        bool(m["bodyOverflow"]),
        list(m["wide"]),
        list(m["broken"]),
        str(m["text"]),
    )
