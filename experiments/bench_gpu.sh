#!/usr/bin/env bash
# Every GPU number of results/bench.md in one device call (see docs/perf-notes.md).
# Run from the repo root on the device machine, after the wheel install line that puts
# mujoco/mjx on PYTHONPATH; logs and JSON go to $OUT. Each stage is time-boxed so the whole
# script ends by DEADLINE seconds; a stage cut short keeps the rows it finished (JSON is
# rewritten after every row).
set -uo pipefail
OUT=${OUT:-/tmp/bench_out}
DEADLINE=${DEADLINE:-460}
mkdir -p "$OUT"
export PYTHONUNBUFFERED=1
T0=$SECONDS
left() { echo $((DEADLINE - (SECONDS - T0))); }
log() { echo "[$((SECONDS - T0))s] $*" | tee -a "$OUT/log.txt"; }

{ nvidia-smi --query-gpu=name,memory.total,driver_version,clocks.sm,clocks.max.sm --format=csv
  nproc; grep -m1 'model name' /proc/cpuinfo
  python3 -c 'import jax, jaxlib, mujoco, numpy; print("jax", jax.__version__, "jaxlib", jaxlib.__version__,
    "mujoco", mujoco.__version__, "numpy", numpy.__version__, jax.devices())'
} 2>&1 | grep -v warp | tee "$OUT/machine.txt"

# stage NAME SECONDS XLA_FLAGS BENCH-ARGS...: one bench process, killed at its time box
stage() {
  local name=$1 box=$2 flags=$3; shift 3
  local t=$(( $(left) < box ? $(left) : box ))
  if (( t < 30 )); then log "skip $name: ${t}s left"; return; fi
  log "start $name (box ${t}s) XLA_FLAGS='$flags' $*"
  XLA_FLAGS=$flags timeout --signal=KILL "$t" python3 -m mjx_biped.cli.bench "$@" \
    --budget $((t * 2 / 3)) --out "$OUT/bench_gpu_$name.json" 2>&1 | grep -v -i warp | tee -a "$OUT/log.txt"
  log "end $name rc=${PIPESTATUS[0]}"
}

D=2.0  # s episodes (2000 steps, seed push at 1 s)
STAGES=${STAGES:-main}  # main: the first call; more: the follow-up call (larger B, the rest of the levers)
if [[ $STAGES == main ]]; then
# 1. default XLA flags: batch sweep, native on the 16 cores, then solver and unroll levers at 16384
stage default 270 "" --batch 1000 4096 16384 --duration $D --repeats 5 --native-batch 1024 4096 \
  --scan-batch 16384 --scan-unroll 4 --scan-solver 2:4 1:4
# 2. command buffers that also capture while loops (the scan and the solver's convergence loop)
stage cb_while 110 "--xla_gpu_enable_command_buffer=+WHILE" --batch 1000 16384 --duration $D --repeats 5 --no-native
# 3. the full explicit list with CONDITIONAL, and the best solver lever under it
stage cb_full 80 "--xla_gpu_enable_command_buffer=FUSION,CUBLAS,CUBLASLT,CUSTOM_CALL,CUDNN,WHILE,CONDITIONAL" \
  --batch 1000 --duration $D --repeats 5 --no-native --scan-batch 1000 --scan-solver 1:4
else
# 4. the levers stage 1 ran out of time for, at 16384; 5. a larger batch, with the best solver lever
# (1 s episodes to fit the lease: steps/s barely depends on length, the sweep compare is in-process)
D=1.0
stage levers16k 120 "" --batch 16384 --duration $D --repeats 3 --native-batch 1024 --native-repeats 1 \
  --scan-solver 1:4 --scan-unroll 4
stage b65k 110 "" --batch 65536 --duration $D --repeats 3 --no-native --scan-solver 1:4
fi
log "done"
