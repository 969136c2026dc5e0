"""What the CLI offers besides running: replay, benchmarks, plots, videos, push sweeps, the study."""
