"""Helpers of the ``pennaview view`` tests: the server as a subprocess, and Debian's chromium."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

__all__ = ["CHROMIUM_ARGS", "chromium_path", "ViewProcess"]

#: How the tests launch chromium: headless, nothing fetched or synced, a fresh profile.
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def chromium_path() -> str:
    """Debian's chromium, else skip with the reason (the README says how to install it)."""
    for name in ("/usr/bin/chromium", "chromium", "chromium-browser"):
        found = shutil.which(name)
        if found:
            return found
    pytest.skip("chromium not found: install it (Debian: apt-get install chromium; `make test` does so "
                "as root) to run the browser tests")


class ViewProcess:
    """``pennaview view ARGS --no-browser`` running; ``url`` is the page's address with its token."""

    def __init__(self, *args: str | os.PathLike, timeout_s: float = 60.0) -> None:
        cmd = [sys.executable, "-m", "pennaview", "view", *map(str, args), "--no-browser", "--port", "0"]
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                     cwd=Path(__file__).resolve().parents[1])
        deadline = time.monotonic() + timeout_s
        line = ""
        while time.monotonic() < deadline:
            line = self.proc.stdout.readline()
            if line.startswith("pennaview view: ") or self.proc.poll() is not None:
                break
        if not line.startswith("pennaview view: "):
            self.proc.kill()
            raise AssertionError(f"view did not start: {line!r} {self.proc.stderr.read()}")
        self.url = line.split(": ", 1)[1].strip()
        self.base, self.token = self.url.split("/?token=")

    def stop(self, sig: int = signal.SIGINT) -> tuple[int, str]:
        """Ctrl-C (or ``sig``), as a user stops it; the exit status and stderr."""
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        try:
            _, err = self.proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            _, err = self.proc.communicate()
            raise AssertionError(f"view did not stop on signal {sig} within 20 s")
        return self.proc.returncode, err
