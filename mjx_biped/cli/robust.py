"""`mjx-biped robust RUN`: a logged champion from N perturbed starts, in MJX and native MuJoCo.

Writes the report to RUN/robustness.json (or --out), records it in the log (attachment
robustness.json, replacing an earlier one; `log.annotate`: the log is rewritten atomically, a log
not closed is left alone with a note) unless --no-log, and prints its table. Exit 2 on a missing or
damaged log or bad options.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from mjx_biped.errors import ConfigError


def add_parser(subparsers, name: str) -> argparse.ArgumentParser:
    p = subparsers.add_parser(name, help="judge a logged champion on perturbed starts (MJX and native MuJoCo)",
                              description=__doc__.split("\n")[0])  # fmt: skip
    p.add_argument("log", help="a champions.mcap, or the run directory holding one")
    p.add_argument("--generation", type=int, default=None, help="generation (default: the last complete)")
    p.add_argument("--starts", type=int, default=32, help="perturbed starts per scenario")
    p.add_argument("--seed", type=int, default=0, help="seed of the starts' draws")
    p.add_argument("--angles", type=float, default=0.01, help="half-width of each hip and knee angle's draw, rad")
    p.add_argument("--pitch", type=float, default=0.01, help="half-width of the torso pitch's draw, rad")
    p.add_argument("--height", type=float, default=0.0005, help="half-width of the body height's draw, m")
    p.add_argument("--rates", type=float, default=0.05, help="half-width of every rate's draw, rad/s (m/s)")
    p.add_argument("--steps", choices=("walking", "logged"), default="walking",
                   help="count steps by the walking rule (no hops, held 0.3 s) or by the log's own rule")  # fmt: skip
    p.add_argument("--no-native", action="store_true", help="MJX only")
    p.add_argument("--out", default=None, help="report JSON (default: robustness.json beside the log)")
    p.add_argument("--no-log", action="store_true", help="do not record the report in the log")
    return p


def run(args: argparse.Namespace) -> int:
    from mjx_biped.log import annotate, read_log
    from mjx_biped.sim import perturb
    from mjx_biped.tools import robustness

    noise = perturb.StartNoise(args.angles, args.pitch, args.height, args.rates)
    if args.starts < 1:
        raise ConfigError(f"--starts: must be >= 1, got {args.starts}")
    log = read_log(args.log)
    rep = robustness.report(log, args.generation, args.starts, args.seed, noise, args.steps, not args.no_native)
    for line in robustness.lines(rep):
        print(line)
    out = Path(args.out) if args.out else Path(log.path).parent / "robustness.json"
    tmp = out.with_name(out.name + ".tmp")
    tmp.write_text(json.dumps(rep, indent=1) + "\n")
    os.replace(tmp, out)  # whole or not at all
    print(f"wrote {out}")
    if not args.no_log:
        why = annotate.why_not(log)
        if why:
            print(f"note: not recorded in {log.path}: {why}", file=sys.stderr)
        else:
            print(f"recorded in {annotate.record_robustness(log, rep)} (attachment robustness.json)")
    return 0
