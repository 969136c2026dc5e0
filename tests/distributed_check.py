"""One process of a local `jax.distributed` cluster on the CPU (run twice by tests/test_sweep_run.py).

    XLA_FLAGS=--xla_force_host_platform_device_count=2 JAX_PLATFORMS=cpu \\
        python tests/distributed_check.py localhost:PORT NUM_PROCESSES PROCESS_ID

Joins the cluster, splits an (8, 3) array over every device of every process with
`mjx_biped.run.sharding` (as a sweep's members would be), sums it in one jitted program, gathers a
sharded result back to every process, and prints one JSON line. Exit 77: the backend refused to
form a multi-process cluster.
"""

from __future__ import annotations

import json
import sys

import jax
import jax.numpy as jnp
import numpy as np
from jax.experimental import multihost_utils


def main(coordinator: str, processes: int, process_id: int) -> dict:
    try:
        jax.distributed.initialize(coordinator_address=coordinator, num_processes=processes, process_id=process_id)
        jax.devices()
    except Exception as e:  # the backend refuses: the caller skips, with this reason
        print(f"jax.distributed refused: {type(e).__name__}: {e}", flush=True)
        sys.exit(77)
    from mjx_biped.run import sharding

    mesh = sharding.mesh()  # every device of every process
    x = np.arange(8 * 3, dtype=np.float32).reshape(8, 3)
    tree = sharding.split_leading({"a": x, "scale": np.float32(2.0)}, mesh, 8)  # the same host data everywhere
    a = tree["a"]
    total, doubled = jax.jit(lambda t: (jnp.sum(t["a"] * t["scale"]), t["a"] * t["scale"]))(tree)
    gathered = multihost_utils.process_allgather(doubled, tiled=True)
    return {
        "process_index": jax.process_index(),
        "process_count": jax.process_count(),
        "devices": len(jax.devices()),
        "local_devices": len(jax.local_devices()),
        "mesh": mesh.size,
        "device_set": len(a.sharding.device_set),
        "fully_addressable": a.is_fully_addressable,
        "local_shards": sorted(list(s.data.shape) for s in a.addressable_shards),
        "sum": float(total),
        "expected_sum": float(np.sum(x * 2)),
        "gathered_ok": bool(np.array_equal(gathered, x * 2)),
    }


if __name__ == "__main__":
    result = main(sys.argv[1], int(sys.argv[2]), int(sys.argv[3]))
    print("RESULT " + json.dumps(result), flush=True)
    jax.distributed.shutdown()
