import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


import contextlib  # noqa: E402
import os  # noqa: E402

import pytest  # noqa: E402


@contextlib.contextmanager
def _atlas_cache(where: Path):
    """TSA_TOPP_CACHE pointing at ``where`` inside the block, restored after it."""
    from tsa_topp.online import CACHE_ENV

    old = os.environ.get(CACHE_ENV)
    os.environ[CACHE_ENV] = str(where)
    try:
        yield where
    finally:
        if old is None:
            os.environ.pop(CACHE_ENV, None)
        else:
            os.environ[CACHE_ENV] = old


@pytest.fixture(autouse=True, scope="session")
def _private_atlas_cache(tmp_path_factory):
    """The online planner's atlases of the whole session in a temporary cache (TSA_TOPP_CACHE), not
    the user's: every session computes the nodes it needs afresh."""
    with _atlas_cache(tmp_path_factory.mktemp("atlas-cache")):
        yield


@pytest.fixture(scope="module")
def module_atlas_cache(tmp_path_factory):
    """A cache directory of the module's own, TSA_TOPP_CACHE while the module runs (a test that
    needs another sets it with monkeypatch): for atlases a module prepares once and then copies,
    damages or compares against."""
    with _atlas_cache(tmp_path_factory.mktemp("module-atlas-cache")) as where:
        yield where
