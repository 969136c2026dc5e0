#!/usr/bin/env bash
# Put what a campaign piece handed back (its $OUT, e.g. the run's files_at folder) into results/campaign,
# after checking every part of its packed state; then commit it (docs/campaign.md):
#   bash experiments/campaign_ingest.sh /path/to/files_at && git add results/campaign && git commit -m "campaign: piece N"
set -euo pipefail
python3 -m mjx_biped.tools.campaign ingest "${1:?usage: experiments/campaign_ingest.sh DIR}"
