import json
import os

import numpy as np
import pytest


@pytest.fixture
def rng():
    return np.random.default_rng(20191115)


def pytest_sessionfinish(session, exitstatus):
    """With LIEAVG_TOLERANCE_AUDIT=FILE, write every `bounds.agree` check to FILE (JSON)."""
    path = os.environ.get("LIEAVG_TOLERANCE_AUDIT")
    if path:
        from bounds import RECORDS

        with open(path, "w") as fh:
            json.dump(RECORDS, fh, indent=1)
