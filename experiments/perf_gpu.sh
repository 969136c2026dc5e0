#!/usr/bin/env bash
# Issue 10's GPU numbers in one device call (results/bench.md, docs/perf-notes.md): the step levers
# with a kernel profile (experiments/perf_probe.py), then the performance figures against their
# targets (`mjx-biped bench --figures`). Run from the repo root on the device machine after the wheel
# install line; JSON and logs go to $OUT. Each stage is time-boxed so the script ends by DEADLINE s.
#   OUT=/tmp/perf DEADLINE=540 GENERATIONS=30 WALK_GENERATIONS=10 experiments/perf_gpu.sh
set -uo pipefail
OUT=${OUT:-/tmp/perf_out}
DEADLINE=${DEADLINE:-540}
GENERATIONS=${GENERATIONS:-200}
WALK_GENERATIONS=${WALK_GENERATIONS:-200}
FIGURES=${FIGURES-stand_run batch_65k native_16k compile ga_vs_bare walk_run mcap_overhead}
PROBE=${PROBE:-1}
VARIANTS=${VARIANTS:-1/4 lib,1/4 unr}  # perf_probe.py names, comma-separated; the first two are also profiled
mkdir -p "$OUT"
export PYTHONUNBUFFERED=1 XLA_PYTHON_CLIENT_PREALLOCATE=false
T0=$SECONDS
left() { echo $((DEADLINE - (SECONDS - T0))); }
log() { echo "[$((SECONDS - T0))s] $*" | tee -a "$OUT/log.txt"; }
quiet() { grep -v -i "warp\|^W0\|^I0" ; }

{ nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader
  nproc; grep -m1 'model name' /proc/cpuinfo
  python3 -c 'import jax, mujoco; print("jax", jax.__version__, "mujoco", mujoco.__version__, jax.devices())'
} 2>&1 | quiet | tee "$OUT/machine.txt"

if [[ $PROBE == 1 ]]; then
  box=$(( $(left) < ${PROBE_BOX:-150} ? $(left) : ${PROBE_BOX:-150} ))
  IFS=, read -r -a variants <<< "$VARIANTS"
  log "probe (box ${box}s): ${variants[*]}"
  MJX_BIPED_COMPILE_CACHE=off timeout --signal=KILL "$box" python3 experiments/perf_probe.py --out "$OUT/probe" \
    --budget $((box * 2 / 3)) --repeats 2 --variants "${variants[@]}" --profile "${variants[@]:0:2}" \
    --profile-steps 100 --big 2>&1 | quiet | tee -a "$OUT/log.txt"
  rm -rf "$OUT"/probe/trace_*/plugins/profile/*/*.xplane.pb  # the perfetto JSON is what we read
fi
box=$(left)
[[ -z $FIGURES ]] && { log "done"; exit 0; }
log "figures (box ${box}s): $FIGURES"
timeout --signal=KILL "$box" python3 -m mjx_biped.cli.bench --figures $FIGURES --generations "$GENERATIONS" \
  --walk-generations "$WALK_GENERATIONS" --out "$OUT/figures.json" 2>&1 | quiet | tee -a "$OUT/log.txt"
log "done"
