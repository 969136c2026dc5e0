"""The biped problem: an experiment file resolved, its GA evaluation (genomes decoded, scored in
MJX), what a run hands its loggers, the reproduction rule and the per-generation history."""
