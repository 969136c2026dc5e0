"""`python -m mjx_biped.tools.campaign`: a piece of device time, ingesting what it handed back, the state.

    piece BOX_SECONDS [--out DIR] [--fresh]   # experiments/campaign.sh: on the device machine
    ingest DIR                                # experiments/campaign_ingest.sh: DIR is what came back
    unpack DEST                               # the committed state's member folders, for study.py
    status                                    # the committed progress file
Errors (a bad plan, a damaged or missing state) are one line on stderr and exit 2.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
from pathlib import Path

from mjx_biped.errors import BipedError
from mjx_biped.tools.campaign import pack, piece
from mjx_biped.tools.campaign import plan as plans

REPO = plans.REPO
COPIED = ("progress.json", "progress.md", "figures.json")


def ingest(src: Path, state: Path) -> list[str]:
    """Check what a piece handed back (`src`: its $OUT) and put it into `state` (results/campaign)."""
    pack.check_limits(src)
    with tempfile.TemporaryDirectory() as tmp:
        pack.unpack(src / "state", Path(tmp))  # every part whole and the stream unpacking, before anything moves
    for name in COPIED:
        try:
            json.loads((src / name).read_text()) if name.endswith(".json") else (src / name).read_text()
        except (OSError, ValueError):
            raise pack.StateError(f"{src / name}: missing or not readable") from None
    dest = state / "state"
    dest.mkdir(parents=True, exist_ok=True)
    for old in dest.iterdir():
        old.unlink()
    copied = []
    for p in sorted((src / "state").iterdir()):
        shutil.copyfile(p, dest / p.name)
        copied.append(f"state/{p.name}")
    for name in COPIED:
        shutil.copyfile(src / name, state / name)
        copied.append(name)
    if (src / "piece.log").is_file():  # the latest piece's log only: the repository keeps no history of them
        data = (src / "piece.log").read_bytes()
        (state / "last_piece.log").write_bytes(data[-400_000:])
        copied.append("last_piece.log")
    return copied


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m mjx_biped.tools.campaign", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    ap.add_argument("--plan", type=Path, default=REPO / "experiments" / "campaign" / "plan.toml")
    ap.add_argument("--state", type=Path, default=REPO / "results" / "campaign", help="the committed state")
    sub = ap.add_subparsers(dest="command", required=True)
    p = sub.add_parser("piece", help="one piece of device time")
    p.add_argument("box", type=float, help="seconds the piece may take, packing included")
    p.add_argument("--out", type=Path, default=Path(os.environ.get("OUT", "/tmp/campaign_out")))
    p.add_argument("--work", type=Path, default=Path(tempfile.gettempdir()) / "campaign" / "work")
    p.add_argument("--fresh", action="store_true", help="start without packed state (the first piece)")
    i = sub.add_parser("ingest", help="put what a piece handed back into --state")
    i.add_argument("src", type=Path)
    u = sub.add_parser("unpack", help="unpack the committed state into DEST")
    u.add_argument("dest", type=Path)
    sub.add_parser("status", help="print the committed progress file")
    a = ap.parse_args(argv)
    try:
        if a.command == "piece":
            plan = plans.load(a.plan)
            if a.box <= plan.grace_s + plan.pack_s:
                raise BipedError(f"box {a.box:g} s: must exceed grace_s + pack_s ({plan.grace_s + plan.pack_s:g} s)")
            rc = piece.run(piece.Piece(plan, a.state, a.out, a.work, a.box, a.fresh))
            print((a.out / "progress.md").read_text())
            return rc
        if a.command == "ingest":
            for name in ingest(a.src, a.state):
                print(f"wrote {a.state / name}")
            return 0
        if a.command == "unpack":
            print(f"unpacked {len(pack.unpack(a.state / 'state', a.dest))} files into {a.dest}")
            return 0
        path = a.state / "progress.md"
        if not path.is_file():
            raise pack.StateError(f"{path}: no progress file (no piece ingested yet)")
        print(path.read_text(), end="")
        return 0
    except BipedError as e:
        print(f"error: {' '.join(str(e).split())}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
