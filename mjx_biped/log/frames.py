"""A champion's episodes as log messages: per-frame views and the exact trajectory.

Per recorded frame (for the drawn scenarios): `/tf` (foxglove.FrameTransforms), `/scene`
(foxglove.SceneUpdate) and `/s{e}/joints` (angles, rates, torques, contacts, COM; rounded,
for plots). Per scenario, once: `/trajectory`, every `Trajectory` field as raw
little-endian bytes (base64), which is what replay compares bit for bit. `gait_dict`: the
gait metrics (`gait.gait_metrics`) of the champion's episodes, for `/champion` and
`/summary`.
"""

from __future__ import annotations

import base64
import math
from collections.abc import Iterator

import jax
import mujoco
import numpy as np

from mjx_biped.errors import LogError
from mjx_biped.log import foxglove, layout
from mjx_biped.log.poses import link_poses
from mjx_biped.problem.champion import RunSpec
from mjx_biped.problem.spec_io import jsonable
from mjx_biped.sim import gait_metrics as gait
from mjx_biped.sim.coords import SEED_NAMES
from mjx_biped.sim.episode import Metrics, Trajectory

_POS = 5  # decimals of positions in the per-frame views

TRAJECTORY_FIELDS = ("time", "qpos", "qvel", "state", "torque", "contacts", "com", "alive", "stage")
_DTYPES = {"float32": np.dtype("<f4"), "int32": np.dtype("<i4"), "bool": np.dtype("bool")}


def _dtype_name(a: np.ndarray) -> str:
    for name, dt in _DTYPES.items():
        if a.dtype == dt or (a.dtype.kind == dt.kind and a.dtype.itemsize == dt.itemsize):
            return name
    raise LogError(f"trajectory: cannot log dtype {a.dtype}")


def trajectory_messages(g: int, traj: Trajectory, record_every: int) -> list[dict]:
    """One exact `/trajectory` message per scenario of a (E, F, ...) trajectory."""
    out = []
    n_scen = np.asarray(traj.time).shape[0]
    for e in range(n_scen):
        fields = {}
        for k in TRAJECTORY_FIELDS:
            a = np.asarray(getattr(traj, k))[e]
            name = _dtype_name(a)
            raw = np.ascontiguousarray(a, dtype=_DTYPES[name]).tobytes()
            fields[k] = {"dtype": name, "shape": list(a.shape), "data": base64.b64encode(raw).decode()}
        frames = int(np.asarray(traj.time).shape[1])
        out.append({"generation": g, "scenario": e, "record_every": record_every, "frames": frames, "fields": fields})
    return out


def decode_trajectory(msg: dict, where: str) -> dict[str, np.ndarray]:
    """The arrays of a `/trajectory` message (schema-checked by the caller)."""
    out = {}
    fields = msg["fields"]
    missing = [k for k in TRAJECTORY_FIELDS if k not in fields]
    if missing:
        raise LogError(f"{where}: trajectory lacks field(s) {missing}")
    for k in TRAJECTORY_FIELDS:
        f = fields[k]
        dt = _DTYPES[f["dtype"]]
        raw = base64.b64decode(f["data"], validate=True)
        shape = tuple(f["shape"])
        if len(raw) != dt.itemsize * math.prod(shape):
            raise LogError(f"{where}: trajectory field {k!r} holds {len(raw)} bytes, not shape {shape} {f['dtype']}")
        out[k] = np.frombuffer(raw, dtype=dt).reshape(shape)
    return out


def metrics_dict(m: Metrics) -> dict:
    """Every Metrics field of (E,)-batched metrics as JSON lists (float32 values exact)."""
    return jsonable({k: np.asarray(getattr(m, k)) for k in Metrics.__dataclass_fields__})


_gait_metrics = jax.jit(gait.gait_metrics, static_argnums=1)


def gait_dict(m: Metrics, duration: float) -> dict[str, list[float]]:
    """The gait metrics of (E,)-batched metrics: {name: [one plain number per scenario]} (float32
    values, exact in JSON). Computed by one jitted program on the current default device, so the
    logger and replay, on the same backend, get the same bits."""
    g = jax.device_get(_gait_metrics(m, float(duration)))
    out = {}
    for k in gait.UNITS:
        v = np.asarray(g[k], np.float32).reshape(-1)
        if not np.all(np.isfinite(v)):
            raise LogError(f"gait metrics: {k} is not finite ({v.tolist()}); gait_metrics promises finite values")
        out[k] = [float(x) for x in v]
    return out


class FrameDrawer:
    """Builds the per-frame messages of a generation's episodes."""

    def __init__(self, native_model: mujoco.MjModel, spec: RunSpec, record_every: int):
        self.model = native_model
        self.painter = foxglove.Painter(native_model)
        self.frame_ns = record_every * round(spec.biped.timestep * 1e9)
        force, length = np.asarray(spec.scenarios.force), np.asarray(spec.scenarios.length)
        start = np.asarray(spec.scenarios.start)
        impulse = np.sum(force * length, axis=-1)
        self.labels = [f"s{e}: {impulse[e]:.3g} N s at {start[e].min():.3g} s" for e in range(force.shape[0])]
        if spec.starts is not None:  # episode e * K + i: scenario e from training start i
            k = spec.starts.count
            self.labels = [f"{lab}, start {i}" for lab in self.labels for i in range(k)]

    def messages(self, g: int, base: int, traj: Trajectory, lanes: list[int]) -> Iterator[tuple[str, int, dict]]:
        """(topic, log time, message) in time order: /tf, /scene, then /s{e}/joints per frame."""
        if not lanes:
            return
        qpos = np.asarray(traj.qpos)
        n = qpos.shape[1]
        drawn = {e: self.painter.lists(link_poses(self.model, qpos[e])) for e in lanes}
        rounded = lambda k, d: {e: np.round(np.asarray(getattr(traj, k))[e], d).tolist() for e in lanes}  # noqa: E731
        state, torque, com, t = rounded("state", 5), rounded("torque", 3), rounded("com", _POS), rounded("time", 6)
        plain = lambda k: {e: np.asarray(getattr(traj, k))[e].tolist() for e in lanes}  # noqa: E731
        contacts, alive, stage = plain("contacts"), plain("alive"), plain("stage")
        topics = {e: layout.JOINTS.format(e=e) for e in lanes}
        for f in range(n):
            ns = base + f * self.frame_ns
            yield layout.TRANSFORMS, ns, self.painter.transforms(drawn, f, ns)
            ents = [foxglove.ground(ns, max(lanes) + 1)]
            for e in lanes:
                label = f"gen {g} {self.labels[e]}"
                ents.append(self.painter.biped(drawn[e], f, ns, e, contacts[e][f], com[e][f], label))
            yield layout.SCENE, ns, foxglove.scene_update(ents)
            for e in lanes:
                s, c = state[e][f], contacts[e][f]
                yield (
                    topics[e],
                    ns,
                    {
                        "timestamp": foxglove.stamp(ns),
                        "generation": g,
                        "scenario": e,
                        "time": t[e][f],
                        "angles": dict(zip(SEED_NAMES, s[:6], strict=True)),
                        "rates": dict(zip(SEED_NAMES, s[6:], strict=True)),
                        "torque": dict(zip(SEED_NAMES, torque[e][f], strict=True)),
                        "contacts": {"left": c[0], "right": c[1]},
                        "com": {"x": com[e][f][0], "z": com[e][f][1]},
                        "alive": alive[e][f],
                        "stage": stage[e][f],
                    },
                )
