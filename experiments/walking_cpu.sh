#!/usr/bin/env bash
# The walking GA runs of results/walking.md at CPU scale, for when no GPU is lent: each
# experiment with a population of POP for GENS generations (5 s or 8 s episodes as in its
# file), one after another, into results/runs/<exp>_cpu. Walking numbers then come from
# `bash experiments/walking_logs.sh` with SUFFIX=_cpu.
set -euo pipefail
POP=${POP:-64}
EXPS=${*:-"walk_gait_hand walk_gait_random walk_ga_staged_pd walk_ga_staged_pd_speed walk_flipper walk_ga_staged_linear walk_ga_staged_linear_speed"}
for e in $EXPS; do
  gens=${GENS:-$([[ $e == walk_gait_* ]] && echo 8 || echo 12)}
  mjx-biped evolve "experiments/$e.toml" --overwrite --out "results/runs/${e}_cpu" --no-mcap \
    --set "run.population=$POP" --set "run.generations=$gens" --set log.interval=2 --set log.checkpoint_every=2
done
