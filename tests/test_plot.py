"""`mjx-biped plot`: from a --no-mcap run's history.csv too; its own file names, created --out
folders, and no file it did not draw replaced without --overwrite."""

import numpy as np
import pytest
from PIL import Image

from mjx_biped.cli.main import main
from mjx_biped.cli.plot import FITNESS_PNG
from mjx_biped.errors import ConfigError
from mjx_biped.tools import plot, pushes

HEADER = "generation,fitness_best,fitness_mean,fitness_std,invalid,best_ever,fitness_resim,reproduces"


@pytest.fixture
def no_mcap_run(tmp_path):
    """A run folder as `evolve --no-mcap` leaves it: history.csv and evolve's own fitness.png."""
    run = tmp_path / "run"
    run.mkdir()
    rows = [f"{g},{g * 0.5},{g * 0.1},0.2,0,{g * 0.5},{g * 0.5},1" for g in range(4)]
    (run / "history.csv").write_text("\n".join([HEADER, *rows, "4,-inf,nan,nan,8,1.5,-inf,0"]) + "\n")
    (run / "fitness.png").write_bytes(b"evolve's plot")
    return run


def test_history_series_reads_every_column(no_mcap_run):
    s = plot.history_series(no_mcap_run / "history.csv")
    assert s["generation"].tolist() == [0, 1, 2, 3, 4]
    assert s["best"][:4].tolist() == [0.0, 0.5, 1.0, 1.5] and s["best"][4] == -np.inf
    assert np.isnan(s["mean"][4]) and s["resim"][3] == 1.5


def test_plot_of_a_no_mcap_run_leaves_evolves_plot(no_mcap_run, capsys):
    assert main(["plot", str(no_mcap_run)]) == 0
    out = capsys.readouterr().out
    png = no_mcap_run / FITNESS_PNG
    assert f"wrote {png}" in out and "no joint plot" in out
    assert (no_mcap_run / "fitness.png").read_bytes() == b"evolve's plot"
    with Image.open(png) as im:
        assert im.size == (640, 560) and im.info["Software"] == plot.SOFTWARE  # two panels: the best on its own scale
    assert plot.made_here(png) and not plot.made_here(no_mcap_run / "fitness.png")
    assert main(["plot", str(no_mcap_run)]) == 0  # its own file: replaced


def test_plot_replaces_no_file_it_did_not_draw(no_mcap_run, capsys):
    out = no_mcap_run / "new" / "sub"  # created, as evolve creates its run folder
    assert main(["plot", str(no_mcap_run), "--out", str(out)]) == 0
    assert plot.made_here(out / FITNESS_PNG)
    (out / FITNESS_PNG).write_bytes(b"someone's notes")
    capsys.readouterr()
    assert main(["plot", str(no_mcap_run), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--overwrite replaces it" in err
    assert (out / FITNESS_PNG).read_bytes() == b"someone's notes"
    assert main(["plot", str(no_mcap_run), "--out", str(out), "--overwrite"]) == 0
    assert plot.made_here(out / FITNESS_PNG)


def test_plot_out_through_a_file_is_exit_2(no_mcap_run, capsys):
    assert main(["plot", str(no_mcap_run), "--out", str(no_mcap_run / "history.csv" / "x")]) == 2
    assert "is not a directory" in capsys.readouterr().err


def test_damaged_history_names_the_column(no_mcap_run):
    (no_mcap_run / "history.csv").write_text("generation,fitness_best\n0,1.0\n")
    with pytest.raises(ConfigError, match=r"missing column\(s\) \['best_ever', 'fitness_mean', 'fitness_std'\]"):
        plot.history_series(no_mcap_run / "history.csv")
    (no_mcap_run / "history.csv").write_text(HEADER + "\n0,x,0,0,0,0,0,1\n")
    with pytest.raises(ConfigError, match="column 'fitness_best': not a number"):
        plot.history_series(no_mcap_run / "history.csv")


@pytest.fixture
def drawn(monkeypatch):
    """The figures the plot functions draw, kept open instead of saved."""
    figs = []
    monkeypatch.setattr(plot, "_save", lambda fig, out: figs.append(fig))
    monkeypatch.setattr(plot.pyplot(), "close", lambda fig=None: None)
    return figs


def _series(mean: float = -6.0) -> dict:
    g = np.arange(5)
    best = np.array([-0.514, -0.5, -0.49, -0.48, -0.474])
    return {"generation": g, "best": best, "best_ever": best, "resim": best, "mean": np.full(5, mean),
            "std": np.full(5, 1.0)}  # fmt: skip


def test_fitness_plot_shows_the_best_on_its_own_scale_with_whole_generations(drawn):
    plot.fitness_plot(_series(), "unused.png", "run")
    pop, top = drawn[0].axes
    lo, hi = top.get_ylim()
    assert hi - lo < 0.1  # the champion's gain of 0.04 fills the lower panel ...
    assert pop.get_ylim()[0] < -6.5  # ... while the upper one spans the population's mean -6 +- 1
    drawn[0].canvas.draw()
    ticks = [t for t in top.get_xticks() if top.get_xlim()[0] <= t <= top.get_xlim()[1]]
    assert ticks and all(float(t).is_integer() for t in ticks)  # 5 generations: no 0.5 ticks


def test_joints_plot_marks_the_push_and_tells_the_legs_apart(drawn):
    t = np.arange(101) * 0.01
    traj = {"time": t, "qpos": np.zeros((101, 7)), "state": np.zeros((101, 12)), "torque": np.zeros((101, 6))}
    plot.joints(traj, "unused.png", "run", pushes=[pushes.Push(0.5, 0.001, 20000.0)])
    for ax in drawn[0].axes:
        left, right, *rest = ax.get_lines()
        assert left.get_linestyle() == "-" and right.get_linestyle() == "--"
        assert left.get_color() != right.get_color() and left.get_linewidth() > right.get_linewidth()
        (mark,) = rest  # the push: a vertical line at its start
        assert list(mark.get_xdata()) == [0.5, 0.5] and mark.get_label() == "push 20 N s"
