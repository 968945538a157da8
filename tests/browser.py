"""A real headless Chromium for the HTML viewer's tests, driven by Playwright.

Browsers cannot be downloaded here (``playwright install`` fails), so the tests use the
system's Chromium (Debian's ``chromium`` package; ``make browser-setup`` installs it as root),
or the one ``TAMP_CHROMIUM`` names. Where Playwright or Chromium is missing the browser tests
skip, saying which and how to get it; with ``TAMP_REQUIRE_BROWSER=1`` (``make test-browser``,
and CI where it can install Chromium) that is a failure instead, so that a machine meant to run
them proves it (docs/reliability.md, "What the test suite may skip").
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

REQUIRE_BROWSER = "TAMP_REQUIRE_BROWSER"
CHROMIUM = "TAMP_CHROMIUM"
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
"""Headless, no GPU (WebGL runs on the CPU), and none of Chromium's own requests (updates,
sync, field trials): a test that sees a request knows the page made it."""


def chromium() -> Path:
    """The Chromium executable to drive, or skip (fail under ``TAMP_REQUIRE_BROWSER=1``)."""
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        _missing("Playwright is not installed: pip install playwright (make install does)")
    named = os.environ.get(CHROMIUM)
    found = named or shutil.which("chromium") or shutil.which("chromium-browser")
    if not found or not Path(found).is_file():
        where = f"{CHROMIUM}={named}" if named else "chromium on PATH"
        _missing(f"no {where}: `make browser-setup` installs Debian's chromium (root, apt)")
    return Path(found)


def _missing(reason: str) -> None:
    if os.environ.get(REQUIRE_BROWSER) == "1":
        pytest.fail(f"{reason} ({REQUIRE_BROWSER}=1: the browser tests must run)", pytrace=False)
    pytest.skip(reason)


@contextmanager
def chromium_session() -> Iterator[Callable[..., object]]:
    """Playwright running, and a function that opens a fresh, offline context of the system's
    Chromium (launched with :data:`ARGS` and its ``extra_args``, in a profile folder of its
    own): every context it opened is closed, and its folder deleted, at the end. One
    Playwright per thread: a second one inside would refuse to start."""
    from playwright.sync_api import sync_playwright

    executable = chromium()
    opened: list[tuple[object, str]] = []
    with sync_playwright() as pw:

        def open_context(extra_args: tuple[str, ...] = (), **options):
            profile = tempfile.mkdtemp(prefix="tamp-chromium-")
            context = pw.chromium.launch_persistent_context(
                profile,
                executable_path=str(executable),
                args=[*ARGS, *extra_args],
                headless=True,
                offline=True,
                **options,
            )
            opened.append((context, profile))
            return context

        try:
            yield open_context
        finally:
            for context, profile in opened:
                context.close()
                shutil.rmtree(profile, ignore_errors=True)


@contextmanager
def browser_context(**options) -> Iterator[object]:
    """One fresh, offline context (:func:`chromium_session`)."""
    with chromium_session() as open_context:
        yield open_context(**options)
