#!/usr/bin/env bash
# .whl_slim/: the wheels a GA run needs on the device machine, small enough to travel with the
# working tree (the device copies tree + carry, 64 MiB in all; .whl/ alone is 41 MB).
# mujoco's wheel loses mujoco/experimental (the studio viewer, 41 of its 73 MB unpacked) and
# the Filament renderer, which no GA run, sweep or replay imports; its RECORD is kept in step.
#   ../shared/device/fetch-wheels.sh ... (fills .whl/), then: bash experiments/slim_wheels.sh
#   device: python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade \
#           --target /tmp/site .whl_slim/*.whl && export PYTHONPATH=/tmp/site:$PWD   (carry .whl_slim)
set -euo pipefail
SRC=$(cd "${SRC:-.whl}" && pwd)
DST=${DST:-.whl_slim}
rm -rf "$DST" && mkdir -p "$DST" && DST=$(cd "$DST" && pwd)
for w in mujoco_mjx trimesh mcap lz4 zstandard typing_extensions jsonschema jsonschema_specifications referencing rpds_py; do
  ls "$SRC"/$w-*.whl > /dev/null 2>&1 || { echo "error: $SRC has no $w wheel (fetch it first)" >&2; exit 2; }
  cp "$SRC"/$w-*.whl "$DST"/
done
wheels=("$SRC"/mujoco-[0-9]*.whl)
[[ ${#wheels[@]} == 1 && -f ${wheels[0]} ]] || { echo "error: expected one mujoco wheel in $SRC" >&2; exit 2; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
( cd "$tmp" && unzip -q "${wheels[0]}" && rm -rf mujoco/experimental mujoco/_render_filament*.so &&
  info=$(ls -d mujoco-*.dist-info) && grep -v -e '^mujoco/experimental/' -e '_render_filament' "$info/RECORD" > R &&
  mv R "$info/RECORD" && zip -q -r -9 "$DST/$(basename "${wheels[0]}")" mujoco "$info" )
du -sh "$DST"
# their sizes, for tests/test_size_budget.py where .whl_slim is absent (CI)
python3 -c 'import json, pathlib, sys; f = {p.name: p.stat().st_size for p in sorted(pathlib.Path(sys.argv[1]).glob("*.whl"))}; pathlib.Path("experiments/wheels_slim.json").write_text(json.dumps({"what": "the sizes of .whl_slim (experiments/slim_wheels.sh writes it): what the device machine receives beside the tracked tree (tests/test_size_budget.py)", "files": f, "total": sum(f.values())}, indent=1) + "\n")' "$DST"
