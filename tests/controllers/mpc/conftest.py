"""The MPC tests' C library cache: one temporary folder per module, never the user's."""

import pytest

from controllers.mpc import c_library


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    path = tmp_path_factory.mktemp("mpc-cache")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(c_library.CACHE_ENV, str(path))
        yield path
