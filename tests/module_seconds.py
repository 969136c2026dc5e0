"""Each test module's seconds (setup, call and teardown summed) from a `pytest --durations=0` output, as
tests/module_seconds.json, which tests/conftest.py orders the modules by: the longest first.

    python3 -m pytest --durations=0 > OUT.txt; python3 tests/module_seconds.py OUT.txt

pytest-xdist's workers take one module at a time in collection order (`--dist loadfile
--no-loadscope-reorder`, pyproject.toml): the longest first, the short ones fill the end, so the two
workers finish together (longest-processing-time-first). The numbers only order; a module missing
from the file goes last, after the ones it lists, in file order.
"""

from __future__ import annotations

import collections
import json
import re
import sys
from pathlib import Path

FILE = Path(__file__).with_name("module_seconds.json")
_LINE = re.compile(r"^\s*([\d.]+)s (setup|call|teardown)\s+(\S+?\.py)::")


def parse(text: str) -> dict[str, float]:
    """Module path -> seconds, from `--durations=0` lines (`1.23s call     tests/test_x.py::test_y`)."""
    seconds: collections.Counter = collections.Counter()
    for line in text.splitlines():
        m = _LINE.match(line)
        if m:
            seconds[m.group(3)] += float(m.group(1))
    return {k: round(v, 1) for k, v in sorted(seconds.items(), key=lambda kv: -kv[1])}


def load() -> dict[str, float]:
    """The committed seconds ({} where the file is missing or damaged: the collection order stays)."""
    try:
        seconds = json.loads(FILE.read_text())["seconds"]
        return {str(k): float(v) for k, v in seconds.items()}
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return {}


def order(nodeids: list[str], seconds: dict[str, float]) -> list[int]:
    """Indices of `nodeids` with the modules by descending seconds (unknown ones last), each module's tests
    kept together and in their order."""
    first = {}
    for i, n in enumerate(nodeids):
        first.setdefault(n.split("::")[0], i)

    def key(i: int) -> tuple:
        module = nodeids[i].split("::")[0]
        return (-seconds.get(module, -1.0), first[module], i)

    return sorted(range(len(nodeids)), key=key)


if __name__ == "__main__":
    if len(sys.argv) != 2:
        raise SystemExit(__doc__)
    parsed = parse(Path(sys.argv[1]).read_text())
    if not parsed:
        raise SystemExit(f"{sys.argv[1]}: no --durations lines")
    doc = {"what": "seconds per test module, the order tests/conftest.py runs them in (tests/module_seconds.py)",
           "seconds": parsed}  # fmt: skip
    FILE.write_text(json.dumps(doc, indent=1) + "\n")
    print(f"wrote {FILE}: {len(parsed)} modules, {sum(parsed.values()):.0f} s")
