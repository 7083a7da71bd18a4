"""Suite-wide fixtures."""

from collections.abc import Iterator

import pytest
import structlog


@pytest.fixture(autouse=True)
def _reset_structlog() -> Iterator[None]:
    """A test that configures logging into its own buffer must not leak that set-up to the next."""
    yield
    structlog.reset_defaults()
