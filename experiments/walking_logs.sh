#!/usr/bin/env bash
# Each walking champion's own MCAP log, made on the CPU (what results/walking.md reports).
# For a finished GA run folder results/runs/<exp>, a one-generation run of the same experiment
# whose every genome is that run's champion (champion.json, init_scale 0): `evolve` writes
# its log like any run's, and `mjx-biped replay` reproduces every number in it. Frames every
# 20 ms (50 ms for the 20 s push tests) keep the logs small. Gait champions (and the hand walker) are also checked at 20 s
# under 10 N s pushes at 16 phases of a step, each forward and backward (33 scenarios).
#   bash experiments/walking_logs.sh [exp ... | hand]  (default: every walking run present, and hand)
# SUFFIX=_cpu takes the champions of experiments/walking_cpu.sh (results/runs/<exp>_cpu).
set -euo pipefail
ROOT=results/walking
mkdir -p "$ROOT"
EXPS=${*:-"walk_ga_staged_linear walk_ga_staged_linear_speed walk_ga_staged_pd walk_ga_staged_pd_speed walk_flipper walk_gait_hand walk_gait_random"}
sets() { for a in "$@"; do printf -- '--set\0%s\0' "$a"; done; }  # each override after its own --set
evolve() {  # experiment file, out name, overrides ...
  local file=$1 name=$2; shift 2
  sets "run.name=\"$name\"" log.record_every=20 "$@" |
    xargs -0 mjx-biped evolve "$file" --overwrite --out "$ROOT/$name" --scene-scenarios 2
  rm -rf "$ROOT/$name/checkpoints"
}
champion() {  # exp, champion.json, out name, overrides ...
  local exp=$1 champ=$2 name=$3; shift 3
  evolve "experiments/$exp.toml" "$name" run.generations=1 run.population=2 ga.elitism=1 'genome.init="file"' \
    "genome.init_file=\"$champ\"" genome.init_scale=0.0 "$@"
}
# 16 push phases: 10 N s at 5.00, 5.04, ..., 5.60 s (a step takes ~0.65 s; the legs mirror), both ways
PUSHES="[[]"
for i in $(seq 0 15); do
  t=$(python3 -c "print(round(5.0 + 0.04 * $i, 2))")
  for f in 10000.0 -10000.0; do PUSHES+=", [{ force = $f, start = $t, length = 0.001 }]"; done
done
PUSHES+="]"
for exp in $EXPS; do
  [[ $exp == hand ]] && continue
  champ=results/runs/$exp${SUFFIX:-}/champion.json
  [[ -f $champ ]] || { echo "skip $exp: no $champ"; continue; }
  champion "$exp" "$champ" "$exp${SUFFIX:-}"
  if [[ $exp == walk_gait_* ]]; then
    champion "$exp" "$champ" "${exp}${SUFFIX:-}_20s_pushes" episode.duration=20.0 "disturbance.scenarios=$PUSHES" \
      'fitness.aggregate="min"' log.record_every=50
  fi
done
if [[ -z ${*:-} || " $* " == *" hand "* ]]; then  # the hand-made walker: its own experiments, and the same 20 s push test
  evolve experiments/walk_hand.toml walk_hand
  evolve experiments/walk_hand_20s.toml walk_hand_20s_pushes "disturbance.scenarios=$PUSHES" 'fitness.aggregate="min"' \
    log.record_every=50
fi
