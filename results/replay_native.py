"""`mjx-biped replay --backend native`'s checks on the last generation of each log given (results/replay.md)."""

import sys

from mjx_biped.log import read_log
from mjx_biped.tools import replay

for p in sys.argv[1:]:
    log = read_log(p)
    r = replay.replay(log, None, "native")
    print(p.split("/")[-2], "ok" if r.ok else "FAILED")
    for c in r.checks:
        print("   ", c.name, "ok" if c.ok else "FAILED", c.detail[:300])
