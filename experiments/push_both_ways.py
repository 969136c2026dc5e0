"""The largest push a run's champion survives forwards and backwards (issue 21's standing target:
60 N s both ways), from the run's own model and episode (its start: exact or settled), every 1 N s.

    python3 experiments/push_both_ways.py results/standing/stand_robust_pd_cpu [--max 100] [--native]
prints one line per direction and writes push_both_ways.json into the run folder. --native: the same
in native MuJoCo too, and the smallest push after which a foot leaves the ground (a stander that
steps: from which push on it steps).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np

from mjx_biped.log.reader import read_log
from mjx_biped.sim import disturbance, native
from mjx_biped.sim.episode import broadcast
from mjx_biped.tools import push_sweep
from mjx_biped.tools.replay import champion_controller, rebuild


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("run", type=Path)
    p.add_argument("--max", type=float, default=100.0, help="largest impulse tried, N s")
    p.add_argument("--native", action="store_true", help="native MuJoCo too, and the push it first steps at")
    a = p.parse_args(argv)
    log = read_log(a.run)
    spec, biped, nm = rebuild(log)
    ctrl = champion_controller(log, log.get(None).generation)
    cfg = dataclasses.replace(spec.objective.episode, record_every=0)
    impulses = np.arange(1.0, a.max + 0.5, 1.0)
    out: dict = {"max_survived_Ns": {}, "max_tried_Ns": a.max}
    for name, sign in (("forward", 1.0), ("backward", -1.0)):
        ok = push_sweep.sweep(biped, ctrl, sign * impulses, cfg).survived  # in the order given: magnitude up
        out["max_survived_Ns"][name] = _largest(ok, impulses, a.max)
        print(f"{name}: survives every push up to {out['max_survived_Ns'][name]:g} N s (1 ms at 1 s, "
              f"{cfg.duration:g} s episodes)")  # fmt: skip
        if a.native:
            pushes = disturbance.impulse_sweep(sign * impulses, start=1.0)
            res = native.rollout(nm, spec.biped, *broadcast(ctrl, pushes), dataclasses.replace(cfg, record_every=5))
            lifted = (~np.all(res.contacts, axis=2) & (res.time > 1.0)[None]).any(axis=1)
            n_ok, first = _largest(res.alive & ~res.diverged, impulses, a.max), impulses[lifted]
            out.setdefault("native_max_survived_Ns", {})[name] = n_ok
            out.setdefault("native_first_step_Ns", {})[name] = float(first[0]) if first.size else None
            print(f"  native: survives every push up to {n_ok:g} N s; a foot first leaves the ground after "
                  f"{'no push' if not first.size else f'{first[0]:g} N s'}")  # fmt: skip
    (a.run / "push_both_ways.json").write_text(json.dumps(out) + "\n")
    return 0


def _largest(ok: np.ndarray, impulses: np.ndarray, tried: float) -> float:
    """The largest impulse below the first fall (0 if the smallest falls, `tried` if none does)."""
    fell = np.flatnonzero(~np.asarray(ok))
    return float(impulses[fell[0] - 1]) if fell.size and fell[0] > 0 else (0.0 if fell.size else tried)


if __name__ == "__main__":
    raise SystemExit(main())
