"""The seed study's rows: each experiment of the 2008 report, where its controller comes from, and
how its champion is evaluated (the same pushes for every standing row, the same for every walker).

A GA row's controller is the champion of its sweep's fixed-seed member (`run.seed = 0`); the other
seeds give the spread. A hand-made row's controller is its experiment's start genome, evaluated once.
"""

from __future__ import annotations

import dataclasses

SWEEPS = "experiments/sweeps"  # study_<sweep>.toml: the GA rows' sweep files
FIXED_SEED = 0

# Standing champions: 5 s, no push (scenario 0), the seed's push (1), then 1 ms pushes of +-J N s.
STAND_DURATION = 5.0
PUSH_START = 1.0  # s
SEED_IMPULSE = 20.0  # N s: the seed's 20,000 N for 1 ms
STAND_IMPULSES = tuple(float(j) for j in range(2, 81, 2))  # N s, each way
# Walkers: 10 s, no push (scenario 0), then 10 N s at 16 phases of a step (~0.65 s), each way.
WALK_DURATION = 10.0
WALK_IMPULSE = 10.0
WALK_PUSH_TIMES = tuple(round(4.0 + 0.04 * i, 2) for i in range(16))
RECORD_EVERY = 100  # steps (0.1 s): coarse frames keep the logs small


@dataclasses.dataclass(frozen=True)
class Row:
    key: str  # its evaluation's folder: <root>/eval/<key>
    title: str
    seed: str  # what the seed reported
    kind: str  # "stand" | "walk"
    sweep: str = ""  # GA rows: experiments/sweeps/study_<sweep>.toml, out <root>/<sweep>
    members: tuple[tuple[str, object], ...] = ()  # GA rows: the config keys that pick the row's members
    experiment: str = ""  # hand-made rows: the experiment file
    controller: tuple[str, ...] = ()  # hand-made rows: --set pairs that make its controller

    @property
    def ga(self) -> bool:
        return bool(self.sweep)


ROWS = (
    Row("analytic_lqr", "analytic LQR", "did not stand under the smallest disturbance; gains far below the manual PD's",
        "stand", experiment="experiments/stand_ga_lqr.toml",
        controller=('genome.init="analytic_lqr"', "genome.init_scale=0.0")),
    Row("ga_lqr", "GA LQR (72 genes, random start)", "did not stand", "stand", sweep="stand_ga_lqr",
        members=(("genome.init", "random"),)),
    Row("ga_lqr_seeded", "GA LQR (72 genes, from the analytic LQR)", "- (not tried)", "stand",
        sweep="stand_ga_lqr", members=(("genome.init", "analytic_lqr"),)),
    Row("manual_pd", "manual PD (Kp 1000, Kd 100)", "survives 20 N s; very long settling", "stand",
        experiment="experiments/stand_ga_pd.toml", controller=('genome.init="manual_pd"', "genome.init_scale=0.0")),
    Row("ga_pd", "GA PD (seed's fitness)", "handles a significant push, much higher torques", "stand",
        sweep="stand_ga_pd"),
    Row("ga_pd_torque", "GA PD (torque-aware fitness)", "- (not tried)", "stand", sweep="stand_ga_pd_torque"),
    Row("ga_staged_linear", "GA 3-stage linear (237 genes)", "no step", "walk", sweep="walk_ga_staged_linear"),
    Row("ga_staged_pd", "GA 3-stage PD (39 genes)", "at most one step", "walk", sweep="walk_ga_staged_pd"),
    Row("flipper", "GA 3-stage PD, ankle limit off (flipper)", "at most one step (flips)", "walk",
        sweep="walk_flipper"),
    Row("hand_walker", "hand-made walker (PD with trajectories)", "10 steps and stop; hand-tweaked per step", "walk",
        experiment="experiments/walk_hand.toml"),
    Row("evolved_gait", "evolved gait (ours: from the hand walker)", "- (not tried)", "walk", sweep="walk_gait_hand"),
)  # fmt: skip
SWEEP_NAMES = tuple(dict.fromkeys(r.sweep for r in ROWS if r.ga))


def sweep_file(sweep: str) -> str:
    return f"{SWEEPS}/study_{sweep}.toml"


def _push(force_ns: float, start: float) -> str:
    return f"{{ force = {force_ns * 1000.0!r}, start = {start!r}, length = 0.001 }}"


def scenarios(kind: str) -> str:
    """The evaluation's push scenarios as a TOML value (for --set disturbance.scenarios=...)."""
    if kind == "stand":
        pushes = [_push(SEED_IMPULSE, PUSH_START)]
        pushes += [_push(s * j, PUSH_START) for j in STAND_IMPULSES for s in (1.0, -1.0)]
    else:
        pushes = [_push(s * WALK_IMPULSE, t) for t in WALK_PUSH_TIMES for s in (1.0, -1.0)]
    return "[[], " + ", ".join(f"[{p}]" for p in pushes) + "]"


def evaluation(row: Row, base: str, champion: str | None) -> tuple[str, list[str]]:
    """The experiment file and --set pairs of a row's evaluation: a one-generation run whose every
    genome is the controller (`champion` for a GA row), under the row kind's pushes."""
    start = ['genome.init="file"', f'genome.init_file="{champion}"', "genome.init_scale=0.0"] if champion else []
    duration = STAND_DURATION if row.kind == "stand" else WALK_DURATION
    sets = [
        f'run.name="{row.key}"', "run.generations=1", "run.population=2", "ga.elitism=1", *row.controller, *start,
        f"episode.duration={duration!r}", f"disturbance.scenarios={scenarios(row.kind)}", "log.interval=1",
        "log.checkpoint_every=0", f"log.record_every={RECORD_EVERY}",
    ]  # fmt: skip
    return base, sets
