#!/usr/bin/env bash
# The walking GA rows of results/walking.md evolved again under issue 21's rules, at CPU scale
# (issue 21: "Re-run the walking rows under these rules"): a body with human joint ranges on the
# stiffer floor (model.joint_ranges, model.solref_timeconst = 0.01), the settled start, a shin,
# thigh, torso or head on the floor is a fall, steps counted by the walking rule, and every genome
# scored from 4 perturbed starts drawn fresh each generation. Population POP (64) for 12 generations
# (the seed spaces) or 8 (the gaits), one run after another into results/runs/<exp>_rules_cpu.
# Fitness: the rows on the seed's `walking` keep it (its step term then pays walking steps only);
# the rows on `walking_speed` (the *_speed rows and the gaits) take issue 21's `walking_gait`.
# Then each champion's own MCAP log into results/walking/<exp>_rules_cpu (a one-generation run of
# the same experiment and overrides whose genomes are the champion, as walking_logs.sh's
# `champion`), `mjx-biped robust` on it (32 fresh perturbed starts, MJX and native MuJoCo) and its
# walk.gif / joints.png (`mjx-biped replay --render`; RENDER=0 skips them).
#   bash experiments/walking_rules_cpu.sh [exp ...]   (default: all seven walking rows)
#   POP=32 bash experiments/walking_rules_cpu.sh walk_gait_hand   # a smaller gait run
# On one core of the 2-core CPU (`taskset -c 1 bash ...`): 2-5 min a seed-space GA run and 8-11 min a
# gait run, 56 min for all seven with the logs, robustness and GIFs (results/walking.md, "The walking
# rows re-evolved under issue 21's rules"). The GA runs keep their checkpoints (--resume); the logs don't.
set -euo pipefail
export MUJOCO_GL=${MUJOCO_GL:-egl}
POP=${POP:-64}
ROOT=results/walking
mkdir -p "$ROOT"
EXPS=${*:-"walk_ga_staged_pd walk_ga_staged_pd_speed walk_ga_staged_linear walk_ga_staged_linear_speed walk_flipper walk_gait_hand walk_gait_random"}
RULES=(model.joint_ranges=true model.solref_timeconst=0.01 'episode.start="settled"' episode.link_fall=true
  'episode.steps="walking"' starts.count=4 'starts.draws="generation"')
sets() { for a in "$@"; do printf -- '--set\0%s\0' "$a"; done; }  # each override after its own --set
overrides() {  # exp: the rules, and walking_gait for the rows that used walking_speed
  printf '%s\n' "${RULES[@]}"
  if grep -q '^name = "walking_speed"' "experiments/$1.toml"; then echo 'fitness.name="walking_gait"'; fi
}
for exp in $EXPS; do
  name=${exp}_rules_cpu
  gens=${GENS:-$([[ $exp == walk_gait_* ]] && echo 8 || echo 12)}
  mapfile -t rules < <(overrides "$exp")
  # the GA run
  sets "run.population=$POP" "run.generations=$gens" log.interval=2 log.checkpoint_every=2 "${rules[@]}" |
    xargs -0 mjx-biped evolve "experiments/$exp.toml" --overwrite --out "results/runs/$name" --no-mcap
  # its champion's own log: one generation whose every genome is the champion
  champ=results/runs/$name/champion.json
  sets "run.name=\"$name\"" log.record_every=20 run.generations=1 run.population=2 ga.elitism=1 'genome.init="file"' \
    "genome.init_file=\"$champ\"" genome.init_scale=0.0 "${rules[@]}" |
    xargs -0 mjx-biped evolve "experiments/$exp.toml" --overwrite --out "$ROOT/$name" --scene-scenarios 2
  rm -rf "$ROOT/$name/checkpoints"
  mjx-biped robust "$ROOT/$name"  # 32 fresh perturbed starts, MJX and native: robustness.json
  if [[ ${RENDER:-1} != 0 ]]; then
    mjx-biped replay "$ROOT/$name/champions.mcap" --render "$ROOT/$name/walk.gif" --fps 10 \
      --plot "$ROOT/$name/joints.png" > /dev/null
  fi
done
