"""The largest push a run's champion survives forwards and backwards (issue 21's standing target:
60 N s both ways), from the run's own model and episode (its start: exact or settled), every 1 N s.

    python3 experiments/push_both_ways.py results/standing/stand_robust_pd_cpu [--max 100]
prints one line per direction and writes push_both_ways.json into the run folder.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np

from mjx_biped.log.reader import read_log
from mjx_biped.tools import push_sweep
from mjx_biped.tools.replay import champion_controller, rebuild


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("run", type=Path)
    p.add_argument("--max", type=float, default=100.0, help="largest impulse tried, N s")
    a = p.parse_args(argv)
    log = read_log(a.run)
    spec, biped, _ = rebuild(log)
    ctrl = champion_controller(log, log.get(None).generation)
    cfg = dataclasses.replace(spec.objective.episode, record_every=0)
    impulses = np.arange(1.0, a.max + 0.5, 1.0)
    out = {}
    for name, sign in (("forward", 1.0), ("backward", -1.0)):
        ok = push_sweep.sweep(biped, ctrl, sign * impulses, cfg).survived  # in the order given: magnitude up
        fell = np.flatnonzero(~ok)
        out[name] = float(impulses[fell[0] - 1]) if fell.size and fell[0] > 0 else (0.0 if fell.size else a.max)
        print(f"{name}: survives every push up to {out[name]:g} N s (1 ms at 1 s, {cfg.duration:g} s episodes)")
    (a.run / "push_both_ways.json").write_text(json.dumps({"max_survived_Ns": out, "max_tried_Ns": a.max}) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
