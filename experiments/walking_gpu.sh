#!/usr/bin/env bash
# The walking GA runs of results/walking.md on one GPU, in resumable pieces.
# Run from the repo root on the device machine after the wheel install line (PYTHONPATH has
# mujoco/mjx and the repo). Every experiment runs as its own `mjx-biped evolve` process, all
# at once on the one GPU (each is latency-bound at B = 1000-4000, so they overlap), until
# BOX seconds; then each gets SIGINT, writes a checkpoint of its last finished chunk and
# exits. A later call with the run folders carried back resumes them (--resume).
# Champions' MCAP logs are made afterwards on the CPU (see results/walking.md): on the GPU
# the logger's synchronous re-simulations would cost more than the generations.
set -uo pipefail
OUT=${OUT:-/tmp/walk_out}
BOX=${BOX:-480}
RUNS=${RUNS:-results/runs}
EXPS=${EXPS:-"walk_gait_hand walk_gait_random walk_ga_staged_pd walk_ga_staged_pd_speed walk_ga_staged_linear walk_ga_staged_linear_speed walk_flipper"}
mkdir -p "$OUT"
export PYTHONUNBUFFERED=1 XLA_PYTHON_CLIENT_PREALLOCATE=false
{ nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader
  python3 -c 'import jax, mujoco; print("jax", jax.__version__, "mujoco", mujoco.__version__, jax.devices())'
} 2>&1 | grep -v -i warp | tee "$OUT/machine.txt"

pids=()
for e in $EXPS; do
  resume=""
  [[ -d $RUNS/$e/checkpoints ]] && resume="--resume"
  ( timeout --signal=INT --kill-after=60 "$BOX" python3 -m mjx_biped.cli.main evolve "experiments/$e.toml" \
      --out "$RUNS/$e" --no-mcap $resume > "$OUT/$e.log" 2>&1; echo "rc=$?" >> "$OUT/$e.log" ) &
  pids+=($!)
done
for p in "${pids[@]}"; do wait "$p"; done
mkdir -p "$OUT/runs"
for e in $EXPS; do
  [[ -d $RUNS/$e ]] && cp -r "$RUNS/$e" "$OUT/runs/"
  printf '%-30s %s\n' "$e" "$(grep -E 'generation|rc=' "$OUT/$e.log" | tail -n 2 | tr '\n' ' ')"
done
