"""Whether run folders hold the same bits: history.csv (timing columns aside), champion.json, the
latest checkpoint's GA state, and every champion's logged trajectory and summary in champions.mcap.

    python experiments/same_bits.py RUN_A RUN_B [RUN_C ...]   # exit 0: all equal to RUN_A

Prints one line per folder: a digest of each part, and the parts that differ from RUN_A's.
(docs/reproducibility.md uses it to show what decides a run's bits.)
"""

from __future__ import annotations

import csv
import hashlib
import json
import sys
from pathlib import Path

import numpy as np

from mjx_biped.log import read_log
from mjx_biped.problem.history import TIMING
from mjx_biped.run import checkpoint

# champion.json / summary keys that are wall-clock or machine facts, not results
CLOCK = ("wall_s", "compile_s", "resim_s", "steps_per_s_mean")


def _h(parts) -> str:
    h = hashlib.sha256()
    for p in parts:
        h.update(p if isinstance(p, bytes) else str(p).encode())
    return h.hexdigest()[:12]


def digests(run: Path) -> dict[str, str]:
    out = {}
    rows = list(csv.DictReader((run / "history.csv").open()))
    out["history"] = _h(f"{k}={v};" for r in rows for k, v in r.items() if k not in TIMING)
    champ = json.loads((run / "champion.json").read_text())
    out["champion"] = _h([json.dumps(champ, sort_keys=True)])
    gens = checkpoint.generations(run / "checkpoints")
    if gens:
        data = np.load(checkpoint.path_for(run / "checkpoints", gens[-1]))
        keep = [
            k
            for k in sorted(data.files)
            if k.startswith("state") or (k.startswith("history") and not k.endswith(TIMING))
        ]
        out["checkpoint"] = _h(k.encode() + np.ascontiguousarray(data[k]).tobytes() for k in keep)
    if (run / "champions.mcap").exists():
        log = read_log(run / "champions.mcap")
        parts = []
        for g in sorted(log.generations):
            s = {k: v for k, v in log.get(g).summary.items() if k not in CLOCK}
            parts.append(json.dumps(s, sort_keys=True))
            parts += [np.ascontiguousarray(t[k]).tobytes() for t in log.trajectories(g) for k in sorted(t)]
        out["log"] = _h(parts)
    return out


def main(argv: list[str]) -> int:
    if len(argv) < 2:
        print(__doc__.split("\n\n")[1], file=sys.stderr)
        return 2
    ref = None
    same = True
    for path in map(Path, argv):
        d = digests(path)
        ref = ref or d
        differ = [k for k in d if d[k] != ref.get(k)]
        same &= not differ
        print(f"{path}: " + " ".join(f"{k}={v}" for k, v in d.items()) + (f"  DIFFER: {differ}" if differ else ""))
    print("same bits" if same else "not the same bits")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
