"""The seed-scale campaign (issue 22): any piece of GPU time advances it, the next piece carries on.

A piece (`piece.run`, `experiments/campaign.sh BOX_SECONDS`) unpacks the committed state
(`results/campaign/state/`, `pack`), measures the performance figures not yet measured on this
code (`figures`), advances the study's sweeps until its box nearly ends (SIGINT: each sweep
checkpoints and exits), packs the state again into what a device machine hands back and writes
the progress file (`progress`). `ingest` puts what came back into `results/campaign/`.
The plan (sweeps, scale, figures, budgets) is a TOML file: experiments/campaign/plan.toml.
"""
