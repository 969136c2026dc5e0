"""The run loop: runs and groups of runs chunk by chunk, their folders, checkpoints, resume,
program and compile caches, sharding over devices, champion re-simulation workers, progress."""
