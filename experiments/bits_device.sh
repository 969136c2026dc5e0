#!/usr/bin/env bash
# What decides the bits on the device machine (docs/reproducibility.md), in one device call:
#  1. the same GA run twice on its GPU, each in a fresh process without the compile cache;
#  2. a CPU-only run (JAX_PLATFORMS=cpu) on its host CPU, to compare here with the same run made on
#     another CPU (its champion log must replay here bit for bit);
#  3. each run folder packed into $OUT/bits_runs.tgz, the CPU model into $OUT/bits_machine.txt.
# Run from the repo root after the wheel install line. ~3-4 min on an H100.
#   OUT=/tmp/o bash experiments/bits_device.sh
set -uo pipefail
OUT=${OUT:-/tmp/bits_out}
W=${W:-/tmp/bits}
mkdir -p "$OUT" "$W"
export PYTHONUNBUFFERED=1 XLA_PYTHON_CLIENT_PREALLOCATE=false MJX_BIPED_COMPILE_CACHE=off
{ nvidia-smi --query-gpu=name,driver_version --format=csv,noheader; nproc; grep -m1 'model name' /proc/cpuinfo
  grep -m1 '^flags' /proc/cpuinfo | grep -o 'avx512f\|avx2\|fma' | sort -u | tr '\n' ' '; echo
  python3 -c 'import mjx_biped, jax; from mjx_biped import provenance; print(provenance.bits())'
} 2>&1 | grep -v -i warp | tee "$OUT/bits_machine.txt"
GPU_SETS=(--set run.population=64 --set run.generations=4)
CPU_SETS=(--set run.population=8 --set run.generations=2 --set episode.duration=1.0)
for i in 1 2; do
  timeout 200 python3 -m mjx_biped.cli.main evolve experiments/default.toml --quiet --out "$W/gpu$i" "${GPU_SETS[@]}" \
    > "$OUT/bits_gpu$i.log" 2>&1; echo "gpu$i rc=$?" | tee -a "$OUT/bits_machine.txt"
done
JAX_PLATFORMS=cpu timeout 200 python3 -m mjx_biped.cli.main evolve experiments/default.toml --quiet --out "$W/cpu" \
  "${CPU_SETS[@]}" > "$OUT/bits_cpu.log" 2>&1; echo "cpu rc=$?" | tee -a "$OUT/bits_machine.txt"
python3 experiments/same_bits.py "$W/gpu1" "$W/gpu2" 2>&1 | grep -v -i warp | tee -a "$OUT/bits_machine.txt"
for c in "$W"/*/checkpoints; do ls "$c"/gen_*.npz 2>/dev/null | sort | head -n -1 | xargs -r rm -f; done
tar czf "$OUT/bits_runs.tgz" -C "$W" .
