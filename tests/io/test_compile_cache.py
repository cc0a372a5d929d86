import jax
import pytest

from inrjax.io.compile_cache import ENV, enable_compilation_cache


@pytest.fixture
def no_cache(monkeypatch):
    monkeypatch.delenv(ENV, raising=False)
    before = jax.config.jax_compilation_cache_dir
    jax.config.update("jax_compilation_cache_dir", None)
    yield
    jax.config.update("jax_compilation_cache_dir", before)


def test_cache_goes_under_cache_dir(no_cache, tmp_path):
    path = enable_compilation_cache(tmp_path / "cache")
    assert path == str((tmp_path / "cache" / "jax").resolve())
    assert jax.config.jax_compilation_cache_dir == path and (tmp_path / "cache" / "jax").is_dir()


def test_explicit_setting_wins_and_none_leaves_it_off(no_cache, tmp_path, monkeypatch):
    assert enable_compilation_cache(None) is None and jax.config.jax_compilation_cache_dir is None
    monkeypatch.setenv(ENV, str(tmp_path / "mine"))
    assert enable_compilation_cache(tmp_path / "cache") == str(tmp_path / "mine")
    assert not (tmp_path / "cache").exists()
