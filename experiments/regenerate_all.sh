#!/usr/bin/env bash
# Every committed result made again on this CPU by the current code, under the pinned setting
# (docs/reproducibility.md): the standing sweeps and LQR gains, the walking GA runs at CPU scale,
# every MCAP log with its GIFs and tables (experiments/regenerate_logs.sh), and the seed study at
# CPU scale. GPU-made run folders (results/runs/*_h100) cannot be remade here and are kept.
#   bash experiments/regenerate_all.sh        (about 2.5 h on a 2-core CPU; wall times in results/regenerate_wall.txt)
set -euo pipefail
WALL=results/regenerate_wall.txt
: > "$WALL"
step() {  # a command, timed into $WALL
  local t0=$SECONDS
  "$@"
  printf '%6d s  %s\n' $((SECONDS - t0)) "$*" | tee -a "$WALL"
}
python3 -c 'import mjx_biped, json; from mjx_biped import provenance; print(json.dumps(provenance.bits()))' | tee -a "$WALL"
# results/standing.md, results/lqr.md, results/ga_pd.md
step mjx-biped stand --out results/standing_pd.json
step mjx-biped lqr --out results/lqr_gains.json
step mjx-biped stand --controller lqr --gains results/lqr_gains.json --out results/standing_lqr.json
step mjx-biped stand --timestep 0.002 --out results/standing_pd_2ms.json
step mjx-biped stand --controller lqr --gains results/lqr_gains.json --timestep 0.002 --out results/standing_lqr_2ms.json
step mjx-biped stand --controller lqr --timestep 0.002 --out results/standing_lqr_2ms_redesigned.json
step mjx-biped stand --kd 50 --out results/standing_pd_kd50.json
step mjx-biped stand --timestep 0.002 --kd 50 --out results/standing_pd_kd50_2ms.json
step mjx-biped stand --friction 1.0 --out results/standing_pd_mu1.json
step mjx-biped stand --friction 0.6 --out results/standing_pd_mu0.6.json
step mjx-biped stand --no-ankle-limit --out results/standing_pd_noanklelimit.json
step mjx-biped stand --kp 2031.728271484375 4968.96875 4985.1181640625 \
  --kd 299.9921569824219 90.22802734375 76.00978088378906 --out results/standing_ga_pd_h100.json
# results/walking.md: the GA runs at CPU scale, then every log, GIF and table made from them
step bash experiments/walking_cpu.sh
step bash experiments/regenerate_logs.sh
# results/README.md: the seed's study at CPU scale
step python3 experiments/study.py all --scale cpu --overwrite
