"""A written page opened the way a reader opens it: in a real headless Chromium (the machine's own,
driven by playwright), which reports what the reader would meet: a script or console error, a
request that failed, a figure that does not decode, a table without rows, a link to a file that is
not there, a box whose text runs out of it. Full-page screenshots let a reviewer look without a
browser. The browser is a machine requirement, like the C++ compiler (README.md)."""

from __future__ import annotations

import base64
import io
import os
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING
from urllib.parse import unquote, urlsplit

from scenarios.files import atomic_write

if TYPE_CHECKING:
    from playwright.sync_api import BrowserContext

BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable", "chrome")
INSTALL = "apt-get install -y chromium"
# Headless, no sandbox (root in a container), and nothing that reaches out: this machine's network is closed.
ARGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
)
BROWSER_VARIABLE = "WBOS_BROWSER"  # a browser's path, to use instead of the first on PATH


class BrowserUnavailable(RuntimeError):
    """No Chromium or Chrome on this machine."""


@dataclass(frozen=True)
class PageParams:
    widths: tuple[int, ...] = (1280, 760)  # [px] a desktop window, and a narrow one where long lines would overflow
    height: int = 900  # [px] the window; the screenshots are of the whole page
    timeout: float = 30.0  # [s] to load the page


@dataclass
class PageCheck:
    page: Path
    problems: list[str] = field(default_factory=list)  # empty: the page is fine
    images: int = 0
    tables: int = 0
    file_links: int = 0
    screenshots: list[Path] = field(default_factory=list)


def find_browser() -> str:
    """The browser to drive: $WBOS_BROWSER, else the first Chromium or Chrome on PATH."""
    chosen = os.environ.get(BROWSER_VARIABLE)
    if chosen:
        if shutil.which(chosen) is None:
            raise BrowserUnavailable(f"{BROWSER_VARIABLE}={chosen!r} is not an executable")
        return str(shutil.which(chosen))
    for name in BROWSERS:
        found = shutil.which(name)
        if found:
            return found
    raise BrowserUnavailable(
        f"no Chromium or Chrome on this machine (looked for {', '.join(BROWSERS)} on PATH, or ${BROWSER_VARIABLE}): "
        f"the report is checked in a real browser; on Debian or Ubuntu: `{INSTALL}`"
    )


# Run in the page once it has loaded: what a reader would see wrong, as sentences.
INSPECT = """() => {
  const problems = [];
  const images = [...document.images];
  images.forEach((img, i) => {
    if (!img.complete || img.naturalWidth === 0)
      problems.push(`image ${i + 1} (${(img.alt || img.src).slice(0, 80)}) did not decode`);
  });
  const tables = [...document.querySelectorAll('table')];
  tables.forEach((table, i) => {
    if (table.querySelectorAll('tbody tr').length === 0) {
      const caption = table.closest('div.table')?.previousElementSibling?.textContent || '';
      problems.push(`table ${i + 1} (${caption.slice(0, 80)}) has no rows`);
    }
  });
  document.querySelectorAll('pre, code, p, li').forEach((box) => {
    if (box.scrollWidth > box.clientWidth + 1 && getComputedStyle(box).display !== 'inline')
      problems.push(`a ${box.tagName.toLowerCase()} box overflows by ${box.scrollWidth - box.clientWidth} px: `
                    + box.textContent.slice(0, 80));
  });
  if (document.documentElement.scrollWidth > window.innerWidth + 1)
    problems.push(`the page is ${document.documentElement.scrollWidth} px wide in a ${window.innerWidth} px window`);
  const links = [...document.querySelectorAll('a[href]')].map((a) => a.href);
  return {problems, images: images.map((img) => img.currentSrc || img.src), tables: tables.length, links};
}"""


def _missing_file(href: str) -> str | None:
    """The path a file:// link points at when nothing is there; None for any other link."""
    parts = urlsplit(href)
    if parts.scheme != "file":
        return None
    path = Path(unquote(parts.path))
    return None if path.exists() else str(path)


def _truncated(source: str) -> str | None:
    """Why a raster figure's bytes do not decode whole, or None: the browser shows a PNG cut short
    blank with its header's size, which its natural size does not tell apart from a whole one."""
    from PIL import Image, UnidentifiedImageError

    parts = urlsplit(source)
    if parts.scheme == "data":
        header, _, payload = source.partition(",")
        data = base64.b64decode(payload, validate=False) if header.endswith(";base64") else unquote(payload).encode()
    elif parts.scheme == "file" and Path(unquote(parts.path)).is_file():
        data = Path(unquote(parts.path)).read_bytes()
    else:
        return None  # a missing file is its failed request's problem
    try:
        with Image.open(io.BytesIO(data)) as image:
            image.load()
    except UnidentifiedImageError:
        return None  # not a raster format Pillow reads (an SVG): the browser's decoding stands
    except (OSError, SyntaxError, ValueError) as error:
        return f"{type(error).__name__}: {error}"
    return None


def check_page(page: Path, screenshots: Path | None = None, params: PageParams = PageParams()) -> PageCheck:
    """Open `page` in headless Chromium at each of `params.widths`; the problems a reader would
    meet, and with `screenshots` a full-page PNG per width in that folder (<page stem>-<width>.png).
    BrowserUnavailable without a browser; a problem of the page is a line of `problems`, not an error."""
    return check_pages([page], screenshots, params)[0]


def check_pages(pages: list[Path], screenshots: Path | None = None, params: PageParams = PageParams()) -> list[PageCheck]:
    """check_page for several pages, in one browser (starting one takes seconds)."""
    from playwright.sync_api import Error, sync_playwright

    executable = find_browser()
    for page in pages:
        if not Path(page).is_file():
            raise ValueError(f"no page {str(page)!r}")
    with tempfile.TemporaryDirectory(prefix="wbos-browser-") as profile, sync_playwright() as playwright:
        try:
            context = playwright.chromium.launch_persistent_context(
                profile,
                executable_path=executable,
                headless=True,
                args=list(ARGS),
                viewport={"width": params.widths[0], "height": params.height},
            )
        except Error as error:
            raise BrowserUnavailable(f"{executable} did not start: {error.message.splitlines()[0]}") from None
        try:
            return [_check(context, Path(page), screenshots, params) for page in pages]
        finally:
            context.close()


def _check(context: BrowserContext, page: Path, screenshots: Path | None, params: PageParams) -> PageCheck:
    check = PageCheck(page)
    for width in params.widths:
        tab = context.new_page()
        tab.set_viewport_size({"width": width, "height": params.height})
        seen: list[str] = []
        # the handlers live as long as this tab, which closes before the loop rebinds `seen`
        tab.on("pageerror", lambda error: seen.append(f"script error: {error.message}"))  # noqa: B023
        tab.on("console", lambda message: seen.append(f"console error: {message.text}") if message.type == "error" else None)  # noqa: B023
        tab.on("requestfailed", lambda request: seen.append(f"request failed: {request.url[:120]} ({request.failure})"))  # noqa: B023
        tab.goto(page.resolve().as_uri(), wait_until="load", timeout=1000 * params.timeout)
        found = tab.evaluate(INSPECT)
        missing = [path for path in map(_missing_file, found["links"]) if path is not None]
        at = f" at {width} px"
        check.problems += [f"{problem}{at}" for problem in [*seen, *found["problems"]]]
        check.problems += [f"link to a file that does not exist: {path}{at}" for path in missing]
        if width == params.widths[0]:  # the same bytes at every width
            for i, source in enumerate(found["images"]):
                if (why := _truncated(source)) is not None:
                    check.problems.append(f"image {i + 1} ({source[:60]}) is cut short: {why}{at}")
        check.images, check.tables = len(found["images"]), found["tables"]
        check.file_links = sum(urlsplit(href).scheme == "file" for href in found["links"])
        if screenshots is not None:
            png = tab.screenshot(full_page=True)
            check.screenshots.append(atomic_write(screenshots / f"{page.stem}-{width}.png", lambda tmp: tmp.write_bytes(png)))  # noqa: B023 (called at once)
        tab.close()
    return check


__all__ = ["BrowserUnavailable", "INSTALL", "PageCheck", "PageParams", "check_page", "check_pages", "find_browser"]
