"""Running a sweep: members that share a program run together as one vmapped, jitted program.

Every member is planned before anything compiles: a complete run of the same config and
code is kept, a member folder with a checkpoint resumes (an interrupted sweep continues
where it stopped), an empty one starts. Members with equal `run_loop.program_key` and
equal generation done form a group: their GA states, GA params and problem contexts are
stacked and advanced by one compiled chunk, split over the devices by member when there
are several. Groups run one after another; the sweep's table and plot are rewritten after
each group, and on an interrupt.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path

import jax

from mjx_biped.errors import ConfigError
from mjx_biped.log import LOG_NAME, ChampionLogger
from mjx_biped.run import loop as run_loop
from mjx_biped.run import sharding
from mjx_biped.run.folder import RunDir
from mjx_biped.run.member import MemberRun, RunResult
from mjx_biped.run.progress import Progress
from mjx_biped.sweep import report
from mjx_biped.sweep.progress import SweepProgress
from mjx_biped.sweep.spec import Member, Sweep


@dataclasses.dataclass(frozen=True)
class SweepOptions:
    overwrite: bool = False  # replace every member's run (else complete ones are kept, others resume)
    mcap: bool = True  # each member logs its champions to <member>/champions.mcap
    scene_scenarios: int = 4
    devices: int | None = None  # split members over this many devices (None: all that divide a group evenly)
    allow_code_change: bool = False
    allow_setting_change: bool = False  # resume members checkpointed under another bit-deciding setting


@dataclasses.dataclass(frozen=True)
class SweepResult:
    results: dict[str, RunResult]  # member name -> its run
    kept: list[str]  # members complete before (same config and code), not run again
    groups: list[list[str]]  # the members of each group that ran, in order
    written: list[Path]  # the report's files


def _member_run(sweep: Sweep, m: Member, opts: SweepOptions, progress) -> MemberRun | None:
    """The member's run made ready, or None when its folder already holds it, complete."""
    settings, problem = m.experiment.settings(), m.experiment.problem()
    run_dir = RunDir(sweep.out / m.name)
    if not opts.overwrite and run_dir.finished(settings.toml, problem.code_digest()):
        return None
    resume = not opts.overwrite and run_dir.holds_run()
    sinks = []
    try:
        resumes = run_dir.plan(resume, opts.overwrite)
        if opts.mcap and problem.timestep is not None:  # a problem with episodes to log
            sinks = [
                ChampionLogger(
                    run_dir.path / LOG_NAME,
                    record_dt=settings.log.record_every * problem.timestep,
                    scene_scenarios=opts.scene_scenarios,
                    overwrite=opts.overwrite,
                    resume=resumes,
                )
            ]
        meta = {"sweep": str(sweep.path), "member": m.name}
        return MemberRun(settings, problem, run_dir.path, lambda: run_loop.generations_for(settings, problem),
                         problem.context, sinks, resumes, opts.overwrite, progress.member(m.name), meta,
                         opts.allow_code_change, opts.allow_setting_change)  # fmt: skip
    except ConfigError as e:
        where = f"{sweep.path}: member {m.name} ({run_dir.path})"
        raise ConfigError(f"{where}: {e}; --overwrite starts it afresh") from None


def groups(runs: dict[str, MemberRun]) -> list[list[str]]:
    """Member names grouped by program and generation done, in member order."""
    out: dict[tuple, list[str]] = {}
    for name, r in runs.items():
        out.setdefault((r.program, r.done), []).append(name)
    return list(out.values())


def member_sharding(count: int, devices: int | None) -> Callable | None:
    """How a group of `count` members is split over the devices: over the most devices (up to
    `devices`, default all) that divide it evenly; None for one device."""
    n = devices or len(jax.devices())
    use = max(d for d in range(1, n + 1) if count % d == 0)
    return sharding.members(sharding.mesh(use), count) if use > 1 else None


def run_sweep(sweep: Sweep, opts: SweepOptions, progress: SweepProgress | None = None) -> SweepResult:
    """Run (or continue) every member of the sweep and write its report."""
    if opts.devices is not None:
        sharding.mesh(opts.devices)  # a bad --devices fails before any member is touched
    progress = progress or SweepProgress(Progress(0, quiet=True))
    runs: dict[str, MemberRun] = {}
    kept = []
    for m in sweep.members:
        r = _member_run(sweep, m, opts, progress)
        if r is None:
            kept.append(m.name)
        else:
            runs[m.name] = r
    plan = groups(runs)
    progress.groups = len(plan)
    if kept:
        progress.message(f"kept {len(kept)} complete member(s) (same config and code): {', '.join(kept)}")
    results: dict[str, RunResult] = {}
    ran = []
    try:
        for names in plan:
            group = [runs[n] for n in names]
            progress.start_group(names, group[0].settings.generations, group[0].done)
            shard = member_sharding(len(group), opts.devices)
            for name, res in zip(names, run_loop.run_group(group, batched=True, shard=shard), strict=True):
                results[name] = res
            ran.append(names)
            report.write(sweep)
            # free the group's compiled programs: on a CPU each holds ~2750 memory mappings, and Linux
            # allows a process 65530 (tests/conftest.py), so a long sweep must not keep them all
            run_loop.clear_programs()
            jax.clear_caches()
    except KeyboardInterrupt:
        report.write(sweep)
        raise
    finally:
        progress.close()
    return SweepResult(results, kept, ran, report.write(sweep))
