"""Headless Chromium for the tests: a screenshot of a page, and pixel counts on it.

Debian's ``chromium`` package. On a machine without it the first browser test installs it from
Debian's registry (as root, with apt-get; about a minute), so ``pytest -q`` on a fresh machine
runs the browser tests instead of skipping them. Each call uses a fresh profile folder and the
flags that work on a machine with no screen, no GPU and no network but the registries.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
from PIL import Image

FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--no-first-run",
    "--disable-component-update",
    "--disable-sync",
    "--disable-quic",
    "--hide-scrollbars",
    "--mute-audio",
]
SIZE = (640, 480)


def chromium() -> str:
    """The Chromium executable; installed from Debian's packages when missing."""
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    if path is None:
        _install_chromium()
        path = shutil.which("chromium")
    if path is None:
        raise AssertionError("Chromium is not installed and could not be: apt-get install -y chromium")
    return path


def _install_chromium() -> None:
    """apt-get install chromium (Debian's package), when we are root and apt-get is there."""
    import os

    if os.geteuid() != 0 or shutil.which("apt-get") is None:
        raise AssertionError("the browser tests need Chromium: run 'apt-get install -y chromium' as root")
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    for command in (
        ["apt-get", "update", "-qq"],
        ["apt-get", "install", "-y", "-qq", "--no-install-recommends", "chromium"],
    ):
        proc = subprocess.run(command, capture_output=True, text=True, timeout=900, env=env)
        if proc.returncode != 0:
            raise AssertionError(f"{' '.join(command)} failed ({proc.returncode}): {proc.stderr[-1500:]}")


def screenshot(
    url: str, out: Path, *, budget_ms: int = 3000, size=SIZE, timeout_s: float = 120, attempts: int = 1
) -> np.ndarray:
    """Open ``url``, let ``budget_ms`` of virtual time pass, save a PNG; return it as RGB uint8.
    ``attempts`` > 1 opens it again with a fresh profile when Chromium hangs past ``timeout_s``."""
    out = Path(out)
    for attempt in range(attempts):
        with tempfile.TemporaryDirectory(prefix="chromium-profile-", ignore_cleanup_errors=True) as profile:
            try:
                proc = subprocess.run(
                    [
                        chromium(),
                        *FLAGS,
                        f"--user-data-dir={profile}",
                        f"--window-size={size[0]},{size[1]}",
                        f"--virtual-time-budget={budget_ms}",
                        f"--screenshot={out}",
                        url,
                    ],
                    capture_output=True,
                    text=True,
                    timeout=timeout_s,
                )
                break
            except subprocess.TimeoutExpired:
                if attempt == attempts - 1:
                    raise
    assert out.is_file(), f"no screenshot (exit {proc.returncode}): {proc.stderr[-2000:]}"
    return np.asarray(Image.open(out).convert("RGB"))


def wait_until_served(url: str, *, timeout_s: float = 60) -> None:
    """Return once ``url`` answers HTTP 200 (a server that has just printed its URL)."""
    import time
    import urllib.request

    deadline = time.monotonic() + timeout_s
    while True:
        try:
            with urllib.request.urlopen(url, timeout=5) as response:
                if response.status == 200:
                    return
        except OSError:
            pass
        if time.monotonic() > deadline:
            raise AssertionError(f"{url} did not answer within {timeout_s:g} s")
        time.sleep(0.2)


def changed_pixels(a: np.ndarray, b: np.ndarray, *, threshold: int = 40) -> int:
    """Pixels whose colour differs by more than ``threshold`` in some channel."""
    assert a.shape == b.shape
    return int(np.count_nonzero(np.abs(a.astype(int) - b.astype(int)).max(axis=2) > threshold))
