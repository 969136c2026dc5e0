#!/usr/bin/env bash
# What decides a run's bits (docs/reproducibility.md): one small experiment run under the pinned
# setting, again under it, under the host's own code generation (AVX-512 where the CPU has it,
# oneDNN's and YNNPACK's kernels picked for this CPU) and under SSE4_2, then, where qemu-user is
# installed (Debian: qemu-user), pinned on emulated CPUs: an AMD EPYC-Rome and an Intel Haswell,
# both AVX2 without AVX-512. Each run folder is compared with the first (experiments/same_bits.py)
# and its champion log replayed here (`mjx-biped replay`: bit-identical where the setting matches).
#   bash experiments/bits_matrix.sh [OUT]      (default /tmp/bits_matrix; ~45 min on 2 cores with qemu)
set -uo pipefail
OUT=${1:-/tmp/bits_matrix}
mkdir -p "$OUT"
PY=$(python3 -c 'import sys; print(sys.executable)')
SETS=(--set run.population=16 --set run.generations=4 --set episode.duration=1.0)
export MJX_BIPED_COMPILE_CACHE=off
HOST="--xla_cpu_max_isa=AVX512 --xla_cpu_experimental_ynn_fusion_type=dot"  # what an unpinned AVX-512 host runs
run() {  # name, command prefix ... : one evolve into $OUT/<name>
  local name=$1; shift
  rm -rf "${OUT:?}/$name"
  local t0=$SECONDS
  "$@" "$PY" -m mjx_biped.cli.main evolve experiments/default.toml --quiet --out "$OUT/$name" "${SETS[@]}" \
    > "$OUT/$name.log" 2>&1
  echo "$name: rc=$? $((SECONDS - t0)) s" | tee -a "$OUT/runs.txt"
}
: > "$OUT/runs.txt"
run pinned env
run pinned_again env
run host env XLA_FLAGS="$HOST" ONEDNN_MAX_CPU_ISA=ALL
run sse4_2 env XLA_FLAGS=--xla_cpu_max_isa=SSE4_2 ONEDNN_MAX_CPU_ISA=SSE41
if command -v qemu-x86_64 > /dev/null; then
  run qemu_epyc_rome qemu-x86_64 -cpu EPYC-Rome
  run qemu_haswell qemu-x86_64 -cpu Haswell-v4
fi
names=(pinned pinned_again host sse4_2)
[[ -d $OUT/qemu_epyc_rome ]] && names+=(qemu_epyc_rome qemu_haswell)
python3 experiments/same_bits.py "${names[@]/#/$OUT/}" 2>&1 | grep -v -i warp | tee "$OUT/same_bits.txt"
for n in "${names[@]}"; do  # each log replayed here, under the pinned setting
  mjx-biped replay "$OUT/$n" 2>&1 | grep -E "compared|error" | sed "s|^|$n: |" | tee -a "$OUT/replays.txt"
done
