"""The PostgreSQL server of the shared-study tests (``tests/test_zoo.py``, ``tests/test_reproduce.py``)."""

from __future__ import annotations

import os
import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _reachable(url: str) -> bool:
    import psycopg2

    try:
        psycopg2.connect(url).close()
    except psycopg2.OperationalError:
        return False
    return True


@pytest.fixture(scope="session")
def postgres_url() -> Iterator[str]:
    """``SB3_ROBUST_POSTGRES_URL`` (set by .ci/run), else a local server started by .ci/start_postgres.sh."""
    url = os.environ.get("SB3_ROBUST_POSTGRES_URL")
    if not url:
        started = subprocess.run(
            ["bash", str(REPO / ".ci" / "start_postgres.sh")],
            env={**os.environ, "SB3_ROBUST_PG_NO_INSTALL": "1"},
            capture_output=True,
            text=True,
        )
        url = (
            started.stdout.strip().splitlines()[-1]
            if started.returncode == 0 and started.stdout.strip()
            else ""
        )
    if not url or not _reachable(url):
        message = (
            "no PostgreSQL server could be started locally: install Debian's postgresql package and run "
            ".ci/start_postgres.sh as root, or set SB3_ROBUST_POSTGRES_URL"
        )
        if os.environ.get("CI"):
            pytest.fail(f"{message} (.ci/run starts one: this must not be skipped in CI)")
        pytest.skip(message)
    yield url
