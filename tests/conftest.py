import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


import pytest  # noqa: E402


@pytest.fixture(autouse=True, scope="session")
def _private_atlas_cache(tmp_path_factory):
    """The online planner's atlases of the whole session in a temporary cache (TSA_TOPP_CACHE), not
    the user's: every session computes the nodes it needs afresh."""
    import os

    from tsa_topp.online import CACHE_ENV

    old = os.environ.get(CACHE_ENV)
    os.environ[CACHE_ENV] = str(tmp_path_factory.mktemp("atlas-cache"))
    yield
    if old is None:
        os.environ.pop(CACHE_ENV, None)
    else:
        os.environ[CACHE_ENV] = old
