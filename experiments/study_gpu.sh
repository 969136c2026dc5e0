#!/usr/bin/env bash
# The GA sweeps of the seed study (experiments/study.py ga) on one GPU, in resumable pieces.
# Run from the repo root on the device machine after the wheel install line (PYTHONPATH has
# mujoco/mjx and the repo; the wheels: .whl_slim from experiments/slim_wheels.sh, carried).
# Each sweep of SWEEPS (experiments/sweeps/study_<name>.toml) is its
# own `mjx-biped sweep` process, all at once on the one GPU (each is latency-bound, so they
# overlap), until BOX seconds; then each gets SIGINT, checkpoints every member's last finished
# chunk and exits. A later call with the member folders back under ROOT resumes them.
# The member folders (the latest checkpoint only) and the logs go to $OUT.
#   OUT=/tmp/o BOX=480 SWEEPS="stand_ga_pd stand_ga_lqr" bash experiments/study_gpu.sh
set -uo pipefail
OUT=${OUT:-/tmp/study_out}
BOX=${BOX:-480}
ROOT=${ROOT:-results/study}
SWEEPS=${SWEEPS:-"stand_ga_lqr stand_ga_pd stand_ga_pd_torque"}
SETS=${SETS:-}  # e.g. "--set run.generations=100"
mkdir -p "$OUT"
export PYTHONUNBUFFERED=1 XLA_PYTHON_CLIENT_PREALLOCATE=false
{ nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader
  nproc
  python3 -c 'import jax, mujoco; print("jax", jax.__version__, "mujoco", mujoco.__version__, jax.devices())'
} 2>&1 | grep -v -i warp | tee "$OUT/machine.txt"

t0=$(date +%s)
pids=()
for s in $SWEEPS; do
  # shellcheck disable=SC2086
  ( timeout --signal=INT --kill-after=45 "$BOX" python3 -m mjx_biped.cli.main sweep "experiments/sweeps/study_$s.toml" \
      --out "$ROOT/$s" --no-mcap $SETS > "$OUT/$s.log" 2>&1; echo "rc=$? wall=$(( $(date +%s) - t0 ))s" >> "$OUT/$s.log" ) &
  pids+=($!)
done
for p in "${pids[@]}"; do wait "$p"; done
for s in $SWEEPS; do
  [[ -d $ROOT/$s ]] || continue
  mkdir -p "$OUT/study"
  # the card and the command, as experiments/study.py ga records them (its table reads run.json)
  printf '{\n "command": "mjx-biped sweep experiments/sweeps/study_%s.toml --out results/study/%s --no-mcap%s",\n "card": "%s"\n}\n' \
    "$s" "$s" "${SETS:+ $SETS}" "$(nvidia-smi --query-gpu=name --format=csv,noheader 2>/dev/null | head -n 1)" > "$ROOT/$s/run.json"
  cp -r "$ROOT/$s" "$OUT/study/"
  for c in "$OUT/study/$s"/m*/checkpoints; do  # keep the latest checkpoint: the next call resumes from it
    [[ -d $c ]] && ls "$c"/gen_*.npz 2>/dev/null | sort | head -n -1 | xargs -r rm -f
  done
  printf '%-22s %s\n' "$s" "$(grep -E 'gen [0-9]+|rc=' "$OUT/$s.log" | tail -n 2 | tr '\n' ' ')"
done
