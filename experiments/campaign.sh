#!/usr/bin/env bash
# One piece of GPU time for the seed-scale campaign (issue 22, docs/campaign.md). Run from the repo
# root on the device machine after the wheel install line (carry .whl_slim):
#   python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade --target /tmp/site \
#     .whl_slim/*.whl && export PYTHONPATH=/tmp/site:$PWD && bash experiments/campaign.sh 540
# It unpacks results/campaign/state, measures the figures not yet measured on this code, advances the
# sweeps of experiments/campaign/plan.toml until BOX_SECONDS nearly end, and packs the state and the
# progress file into $OUT (ingest them here: experiments/campaign_ingest.sh DIR). FRESH=1: the first piece.
set -uo pipefail
BOX=${1:?usage: experiments/campaign.sh BOX_SECONDS}
OUT=${OUT:-/tmp/campaign_out}
export PYTHONUNBUFFERED=1 XLA_PYTHON_CLIENT_PREALLOCATE=false
mkdir -p "$OUT"
python3 -m mjx_biped.tools.campaign ${PLAN:+--plan "$PLAN"} piece "$BOX" --out "$OUT" ${FRESH:+--fresh}
