#!/usr/bin/env bash
# Every committed MCAP log under results/ made again by the current code, with its GIFs and
# plots, then the walking table from the new logs (CPU; about 40 minutes on a 2-core machine).
#   bash experiments/regenerate_logs.sh
# The GA run folders (results/runs/*) are kept: the walking logs are one-generation runs of
# their champions (experiments/walking_logs.sh), the standing videos' logs are made by
# results/videos/make_videos.py.
set -euo pipefail
export MUJOCO_GL=${MUJOCO_GL:-egl}
# which walking logs have a GIF and joint plot (of scenario 0's champion): listed before the runs replace them
drawn=()
for dir in results/walking/*/; do [[ -f $dir/walk.gif || -f $dir/walk_hand.gif ]] && drawn+=("$(basename "$dir")"); done
SUFFIX=_cpu bash experiments/walking_logs.sh walk_ga_staged_linear walk_ga_staged_linear_speed walk_ga_staged_pd \
  walk_ga_staged_pd_speed walk_flipper walk_gait_hand walk_gait_random
bash experiments/walking_logs.sh hand
for name in "${drawn[@]}"; do  # the GIF is marked at a fall and ends soon after it
  dir=results/walking/$name gif=walk.gif
  [[ $name == walk_hand ]] && gif=walk_hand.gif
  rm -f "$dir/$gif" "$dir/joints.png"
  mjx-biped replay "$dir/champions.mcap" --render "$dir/$gif" --fps 10 --plot "$dir/joints.png" > /dev/null
done
python3 results/videos/make_videos.py
python3 experiments/walking_table.py results/walking/*/
python3 results/replay_native.py results/walking/*/champions.mcap  # results/replay.md: native replay of each walker
