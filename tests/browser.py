"""Headless Chromium for the console's tests: Debian's ``chromium`` and ``chromium-driver`` driven by
Selenium, started with a fresh profile and without any network of its own (no downloads at run time)."""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path
from typing import Iterator

import pytest

FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-quic")
AXE = Path(__file__).resolve().parent / "vendor" / "axe-core" / "axe.min.js"


def binaries() -> tuple[str, str]:
    """The chromium and chromedriver binaries; their absence fails the run (they are test
    dependencies: ``.ci/run`` installs them), so the browser tests never pass by not running."""
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    driver = shutil.which("chromedriver")
    if not (chromium and driver):
        pytest.fail("the console's browser tests need Debian's chromium and chromium-driver: "
                    "apt-get install -y chromium chromium-driver (.ci/run does it when root)")
    return chromium, driver


def chromium(profile: Path | None = None, width: int = 1400, height: int = 1000) -> "object":
    """A Selenium Chrome driver on Debian's Chromium, headless, with a fresh user-data-dir."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    binary, driver = binaries()
    options = webdriver.ChromeOptions()
    options.binary_location = binary
    for flag in FLAGS:
        options.add_argument(flag)
    options.add_argument(f"--window-size={width},{height}")
    options.add_argument(f"--user-data-dir={profile or tempfile.mkdtemp(prefix='linkkb-chromium-')}")
    return webdriver.Chrome(service=Service(driver), options=options)


def browser(tmp: Path) -> Iterator["object"]:
    """A driver for one test module, quit at the end."""
    driver = chromium(tmp / "profile")
    try:
        yield driver
    finally:
        driver.quit()


def wait_for(driver, css: str, timeout: float = 30.0, count: int = 1) -> list:
    """The elements matching ``css`` once at least ``count`` are there (fails with the page's text)."""
    from selenium.common.exceptions import TimeoutException
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    try:
        return WebDriverWait(driver, timeout).until(
            lambda d: (lambda found: found if len(found) >= count else False)(d.find_elements(By.CSS_SELECTOR, css)))
    except TimeoutException:
        body = driver.find_element(By.TAG_NAME, "body").text[:2000]
        raise AssertionError(f"no {css!r} (x{count}) after {timeout} s; the page shows:\n{body}") from None


def wait_text(driver, css: str, text: str, timeout: float = 30.0):
    """The first element matching ``css`` once its text holds ``text``."""
    from selenium.common.exceptions import TimeoutException
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    def ready(d):
        for e in d.find_elements(By.CSS_SELECTOR, css):
            try:
                if text in e.text:
                    return e
            except Exception:                    # redrawn between find and read
                pass
        return False
    try:
        return WebDriverWait(driver, timeout).until(ready)
    except TimeoutException:
        body = driver.find_element(By.TAG_NAME, "body").text[:2000]
        raise AssertionError(f"no {css!r} holding {text!r} after {timeout} s; the page shows:\n{body}") from None


def axe_violations(driver) -> list[dict]:
    """axe-core's WCAG 2 A/AA violations of the page as drawn now (axe injected from tests/vendor)."""
    driver.execute_script(AXE.read_text(encoding="utf-8"))
    result = driver.execute_async_script(
        "const done = arguments[arguments.length - 1];"
        "axe.run(document, {runOnly: {type: 'tag', values: ['wcag2a', 'wcag2aa', 'wcag21a', 'wcag21aa']}})"
        ".then(r => done(r.violations.map(v => ({id: v.id, impact: v.impact, help: v.help,"
        " nodes: v.nodes.slice(0, 3).map(n => n.target.join(' '))}))))"
        ".catch(e => done([{id: 'axe-error', impact: 'critical', help: String(e), nodes: []}]));")
    return list(result)
