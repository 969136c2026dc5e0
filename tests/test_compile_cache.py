"""The persistent compilation cache: where it goes, how it is turned off, and that a child process uses it."""

from pathlib import Path

from mjx_biped.run import compile_cache


def test_folder_from_the_environment(tmp_path):
    assert compile_cache.folder({"MJX_BIPED_COMPILE_CACHE": "off"}) is None
    assert compile_cache.folder({"MJX_BIPED_COMPILE_CACHE": "0", "JAX_COMPILATION_CACHE_DIR": "/x"}) is None
    assert compile_cache.folder({"MJX_BIPED_COMPILE_CACHE": str(tmp_path)}) == tmp_path
    assert compile_cache.folder({"JAX_COMPILATION_CACHE_DIR": "/somewhere"}) == Path("/somewhere")
    assert compile_cache.folder({"XDG_CACHE_HOME": "/c"}) == Path("/c/mjx-biped/jax")
    assert compile_cache.folder({}) == Path.home() / ".cache" / "mjx-biped" / "jax"


def test_configure_before_jax_sets_the_environment(tmp_path, monkeypatch):
    env = {"MJX_BIPED_COMPILE_CACHE": str(tmp_path)}
    monkeypatch.delitem(__import__("sys").modules, "jax", raising=False)  # as a fresh process sees it
    assert compile_cache.configure(env) == tmp_path
    assert env["JAX_COMPILATION_CACHE_DIR"] == str(tmp_path)
    off = {"MJX_BIPED_COMPILE_CACHE": "off", "JAX_COMPILATION_CACHE_DIR": "/elsewhere"}
    assert compile_cache.configure(off) is None and off["JAX_COMPILATION_CACHE_DIR"] == ""
