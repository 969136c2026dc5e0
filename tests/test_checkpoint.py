"""Checkpoints: exact round trips, resume = uninterrupted, damaged or foreign files refused, atomic writes."""

from __future__ import annotations

import zipfile

import jax
import numpy as np
import pytest

from mjx_biped.errors import LogError
from mjx_biped.ga import GA, GAOptions
from mjx_biped.problem.history import History
from mjx_biped.problem.toy import ToyProblem
from mjx_biped.run import checkpoint
from mjx_biped.run.generation import Generations

G = 5
TOY = ToyProblem(G, target=0.0)
CTX = TOY.context()


def generations(n: int) -> Generations:
    structure = GAOptions(self_adaptive=True).structure(n, G)
    return Generations(GA(structure, np.full(G, -3.0), np.full(G, 3.0), np.ones(G)), TOY)


@pytest.fixture(scope="module")
def eng() -> Generations:
    return generations(12)


P = GAOptions(self_adaptive=True).params(G)


def run_meta(generation: int, **extra) -> dict:
    """The metadata `run_evolution` writes, which `load` requires."""
    return {"generation": generation, "fingerprint": "abc", "wall_s": 1.5, "name": "t", **extra}


def start(eng: Generations, n: int = 12):
    pop = jax.random.uniform(jax.random.PRNGKey(8), (n, G), minval=-3, maxval=3)
    return eng.init(jax.random.PRNGKey(7), pop, CTX)


def leaves_equal(a, b) -> None:
    for x, y in zip(jax.tree_util.tree_leaves(a), jax.tree_util.tree_leaves(b), strict=True):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
        assert np.asarray(x).dtype == np.asarray(y).dtype


def test_round_trip_is_exact(eng, tmp_path):
    state, stats = eng.run(start(eng), P, CTX, k=3)
    hist = History()
    hist.extend(jax.device_get(stats), 123.0, np.arange(3.0))
    path = checkpoint.save(checkpoint.path_for(tmp_path, 3), state, hist.arrays(), run_meta(3, x="y"))
    got, arrays, meta = checkpoint.load(path, start(eng))
    leaves_equal(got, state)
    back = History.from_arrays(arrays)
    for k, v in hist.columns.items():
        np.testing.assert_array_equal(back.columns[k], v)
    np.testing.assert_array_equal(back.champions, hist.champions)
    assert meta["generation"] == 3 and meta["x"] == "y"
    assert [p.name for p in tmp_path.iterdir()] == ["gen_000003.npz"]  # no temp file left


def test_resume_equals_uninterrupted(eng, tmp_path):
    full, full_stats = eng.run(start(eng), P, CTX, k=6)
    half, half_stats = eng.run(start(eng), P, CTX, k=3)
    hist = History()
    hist.extend(jax.device_get(half_stats), 1.0, np.arange(3.0))
    path = checkpoint.save(checkpoint.path_for(tmp_path, 3), half, hist.arrays(), run_meta(3))
    restored, _, _ = checkpoint.load(path, start(eng))
    rest, rest_stats = eng.run(restored, P, CTX, k=3)
    leaves_equal(rest, full)
    np.testing.assert_array_equal(
        np.concatenate([np.asarray(half_stats.ga.best), np.asarray(rest_stats.ga.best)]), np.asarray(full_stats.ga.best)
    )


def test_foreign_or_damaged_checkpoints_are_refused(eng, tmp_path):
    path = checkpoint.save(tmp_path / "gen_000001.npz", start(eng), {}, run_meta(0))
    bigger = generations(20)
    with pytest.raises(
        LogError, match=r"state\.ga\.pool\.genomes is float32\[12, 5\], the experiment needs float32\[20, 5\]"
    ):
        checkpoint.load(path, start(bigger, n=20))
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


def test_npy_renamed_or_corrupt_compressed_archive_is_refused(eng, tmp_path):
    renamed = tmp_path / "gen_000001.npz"
    np.save(tmp_path / "x.npy", np.arange(4.0))
    (tmp_path / "x.npy").rename(renamed)
    with pytest.raises(LogError, match=r"gen_000001\.npz: .*a single \.npy array"):
        checkpoint.load(renamed, start(eng))
    packed = tmp_path / "packed.npz"
    np.savez_compressed(packed, meta=np.frombuffer(b'{"format": "x"}', np.uint8), a=np.arange(20000.0))
    with zipfile.ZipFile(packed) as z:
        info = z.getinfo("a.npy")
    data = bytearray(packed.read_bytes())
    begin = info.header_offset + 30 + len(info.filename) + len(info.extra)  # the deflate stream of a.npy
    data[begin : begin + 64] = bytes(b ^ 0xFF for b in data[begin : begin + 64])
    packed.write_bytes(bytes(data))
    with pytest.raises(LogError, match=r"packed\.npz: not a readable checkpoint"):
        checkpoint.load(packed, start(eng))


@pytest.fixture(scope="module")
def ran(eng):
    """A state after 3 generations and the history `run_evolution` would checkpoint with it."""
    state, stats = eng.run(start(eng), P, CTX, k=3)
    hist = History()
    hist.extend(jax.device_get(stats), 1.0, np.arange(3.0))
    return state, hist.arrays()


def _drop(d: dict, key: str) -> dict:
    return {k: v for k, v in d.items() if k != key}


BAD_META = [
    (lambda m: _drop(m, "wall_s"), r"meta\.wall_s is missing"),
    (lambda m: _drop(m, "fingerprint"), r"meta\.fingerprint is missing"),
    (lambda m: {**m, "wall_s": "1.5"}, r"meta\.wall_s: expected int or float, got str"),
    (lambda m: {**m, "wall_s": float("nan")}, r"meta\.wall_s: must be finite"),
    (lambda m: {**m, "generation": True}, r"meta\.generation: expected int, got bool"),
    (lambda m: {**m, "generation": 2}, r"meta\.generation is 2, state\.generation is 3"),
    (lambda m: {**m, "name": 5}, r"meta\.name: expected str, got int"),
]


@pytest.mark.parametrize("damage,message", BAD_META, ids=[f"meta-{i}" for i in range(len(BAD_META))])
def test_bad_meta_is_refused(eng, ran, tmp_path, damage, message):
    state, hist = ran
    path = checkpoint.save(tmp_path / "gen_000003.npz", state, hist, damage(run_meta(3)))
    with pytest.raises(LogError, match=r"gen_000003\.npz: " + message):
        checkpoint.load(path, start(eng))


BAD_HISTORY = [
    (lambda h: {**h, "fitness_best": h["fitness_best"][:2]}, r"history\.fitness_best is float64\[2\], expected"),
    (lambda h: {**h, "wall_s": h["wall_s"][:, None]}, r"history\.wall_s is float64\[3, 1\]"),
    (lambda h: {**h, "invalid": np.array(["a", "b", "c"])}, r"history\.invalid is <U1\[3\]"),
    (
        lambda h: {**h, "champion": h["champion"][:, :-1]},
        r"history\.champion is float32\[3, 4\], expected float\[3, 5\]",
    ),
    (lambda h: _drop(h, "champion"), r"history\.champion is missing"),
    (lambda h: _drop(h, "sigma_mean"), r"history\.sigma_mean is missing"),
    (lambda h: {**h, "generation": h["generation"][::-1]}, r"history\.generation is not 0\.\.2 in order"),
    (lambda h: {}, r"history\.champion is missing"),
]


@pytest.mark.parametrize("damage,message", BAD_HISTORY, ids=[f"history-{i}" for i in range(len(BAD_HISTORY))])
def test_bad_history_is_refused(eng, ran, tmp_path, damage, message):
    state, hist = ran
    path = checkpoint.save(tmp_path / "gen_000003.npz", state, damage(hist), run_meta(3))
    with pytest.raises(LogError, match=r"gen_000003\.npz: " + message):
        checkpoint.load(path, start(eng))


def test_missing_term_statistics_are_refused(eng, ran, tmp_path):
    state, hist = ran
    hist = {**hist, "time_champion": np.zeros(3)}  # a term without its _mean and _std columns
    path = checkpoint.save(tmp_path / "gen_000003.npz", state, hist, run_meta(3))
    with pytest.raises(LogError, match=r"history\.time_mean is missing"):
        checkpoint.load(path, start(eng))
