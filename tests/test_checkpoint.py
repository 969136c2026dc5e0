"""Checkpoints: exact round trips, resume = uninterrupted, damaged or foreign files refused, atomic writes."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from mjx_biped import checkpoint
from mjx_biped.errors import LogError
from mjx_biped.ga import Engine, GAOptions, from_score
from mjx_biped.ga.history import History

G = 5


@pytest.fixture(scope="module")
def eng() -> Engine:
    score = from_score(lambda g: -jnp.sum(g**2, axis=1))
    return Engine(GAOptions(self_adaptive=True), np.full(G, -3.0), np.full(G, 3.0), np.ones(G), score)


def start(eng: Engine, n: int = 12):
    return eng.init(jax.random.PRNGKey(7), jax.random.uniform(jax.random.PRNGKey(8), (n, G), minval=-3, maxval=3))


def leaves_equal(a, b) -> None:
    for x, y in zip(jax.tree_util.tree_leaves(a), jax.tree_util.tree_leaves(b), strict=True):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
        assert np.asarray(x).dtype == np.asarray(y).dtype


def test_round_trip_is_exact(eng, tmp_path):
    state, stats = eng.run(start(eng), None, k=3)
    hist = History()
    hist.extend(jax.device_get(stats), 123.0, np.arange(3.0))
    path = checkpoint.save(checkpoint.path_for(tmp_path, 3), state, hist.arrays(), {"generation": 3, "x": "y"})
    got, arrays, meta = checkpoint.load(path, start(eng))
    leaves_equal(got, state)
    back = History.from_arrays(arrays)
    for k, v in hist.columns.items():
        np.testing.assert_array_equal(back.columns[k], v)
    np.testing.assert_array_equal(back.champions, hist.champions)
    assert meta["generation"] == 3 and meta["x"] == "y"
    assert [p.name for p in tmp_path.iterdir()] == ["gen_000003.npz"]  # no temp file left


def test_resume_equals_uninterrupted(eng, tmp_path):
    full, full_stats = eng.run(start(eng), None, k=6)
    half, half_stats = eng.run(start(eng), None, k=3)
    path = checkpoint.save(checkpoint.path_for(tmp_path, 3), half, {}, {})
    restored, _, _ = checkpoint.load(path, start(eng))
    rest, rest_stats = eng.run(restored, None, k=3)
    leaves_equal(rest, full)
    np.testing.assert_array_equal(
        np.concatenate([np.asarray(half_stats.best), np.asarray(rest_stats.best)]), np.asarray(full_stats.best)
    )


def test_foreign_or_damaged_checkpoints_are_refused(eng, tmp_path):
    path = checkpoint.save(tmp_path / "gen_000001.npz", start(eng), {}, {})
    with pytest.raises(LogError, match=r"state\.population is float32\[12, 5\], the experiment needs float32\[20, 5\]"):
        checkpoint.load(path, start(eng, n=20))
    damaged = tmp_path / "damaged.npz"
    damaged.write_bytes(path.read_bytes()[:200])
    with pytest.raises(LogError, match="not a readable checkpoint"):
        checkpoint.load(damaged, start(eng))
    other = tmp_path / "other.npz"
    np.savez(other, meta=np.frombuffer(b'{"format": "something else"}', np.uint8))
    with pytest.raises(LogError, match="not a mjx-biped-ga-checkpoint"):
        checkpoint.load(other, start(eng))
    pickled = tmp_path / "pickled.npz"
    np.savez(pickled, meta=np.array([{"format": checkpoint.FORMAT}], dtype=object))
    with pytest.raises(LogError, match="not a readable checkpoint"):  # object arrays need pickle: refused
        checkpoint.load(pickled, start(eng))
    with pytest.raises(LogError, match="no such checkpoint"):
        checkpoint.load(tmp_path / "missing.npz", start(eng))


def test_failed_write_leaves_the_old_checkpoint(eng, tmp_path, monkeypatch):
    path = checkpoint.save(tmp_path / "gen_000002.npz", start(eng), {}, {"v": 1})
    before = path.read_bytes()

    def broken(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez", broken)
    with pytest.raises(OSError, match="disk full"):
        checkpoint.save(path, start(eng), {}, {"v": 2})
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["gen_000002.npz"]


def test_prune_keeps_the_latest(eng, tmp_path):
    s = start(eng)
    for g in (2, 4, 6, 8):
        checkpoint.save(checkpoint.path_for(tmp_path, g), s, {}, {})
    (tmp_path / "notes.txt").write_text("kept")
    checkpoint.prune(tmp_path, 2)
    assert checkpoint.generations(tmp_path) == [6, 8]
    assert (tmp_path / "notes.txt").exists()
