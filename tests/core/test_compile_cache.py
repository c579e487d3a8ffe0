"""The persistent compilation cache: where it lives, how to turn it off."""

import os
from pathlib import Path

from frugalrl.core import compile_cache


def test_cache_dir_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("FRUGALRL_JAX_CACHE", str(tmp_path / "c"))
    assert compile_cache.cache_dir() == tmp_path / "c"
    monkeypatch.setenv("FRUGALRL_JAX_CACHE", "off")
    assert compile_cache.cache_dir() is None
    assert compile_cache.enable_compilation_cache() is None
    monkeypatch.delenv("FRUGALRL_JAX_CACHE")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert compile_cache.cache_dir() == tmp_path / "xdg" / "frugalrl" / "jax"


def test_enable_points_jax_at_the_folder():
    import jax

    folder = compile_cache.enable_compilation_cache()  # the suite's folder (tests/conftest.py)
    assert folder == Path(os.environ["FRUGALRL_JAX_CACHE"]) and folder.is_dir()
    assert jax.config.jax_compilation_cache_dir == str(folder)
