"""Native MuJoCo (float64) against a logged MJX (float32) episode: where they are comparable, and
how close they must be there (measured on standing and walking logs in results/replay.md)."""

from __future__ import annotations

import numpy as np

# float32 MJX against float64 native MuJoCo over each scenario's `window` (until either falls or the
# feet's contacts differ); the state's tolerance grows by *_per_s a second: float32 rounding adds up
# along a walk (measured in results/replay.md: 8.5 mm by 3 s for the hand walker, within 1e-3 standing)
NATIVE_TOLERANCE = {"qpos": 1e-3, "qpos_per_s": 0.01, "qvel": 0.05, "qvel_per_s": 0.5, "fall_time": 0.02}


def window(a: dict, b: dict) -> tuple[int, str]:
    """Frames [0, end) where two simulators of one episode are comparable, and why it ends ("end",
    "fall": either falls, "contacts": the feet's contacts first differ, a discrete event after which
    float32 and float64 part by more than rounding). Frame 0 is skipped for contacts: MJX records
    them before the first step, the native peer after it."""
    both = np.asarray(a["alive"], bool) & np.asarray(b["alive"], bool)
    differ = np.any(np.asarray(a["contacts"], bool) != np.asarray(b["contacts"], bool), axis=-1)
    differ[0] = False
    stop = ~both | differ
    if not stop.any():
        return len(both), "end"
    end = int(np.argmax(stop))
    return end, ("fall" if not both[end] else "contacts")


def compare(trajs, logged_traj, alive, fall_time, logged_alive, logged_fall) -> list[tuple[str, bool, str]]:
    """(name, ok, detail) checks: within NATIVE_TOLERANCE over each scenario's `window`: qpos/qvel (a
    tolerance that grows with time), and the fall outcome and time where the window reaches the
    fall or the end. trajs: native's per scenario; logged_*: the log's MJX ones."""
    tol = NATIVE_TOLERANCE
    worst = {"qpos": (0.0, 0.0, 0.0), "qvel": (0.0, 0.0, 0.0)}  # (diff / tolerance, diff, time)
    spans, judged, after = [], [], []
    for e, (a, b) in enumerate(zip(trajs, logged_traj, strict=True)):
        end, why = window(a, b)
        t = np.asarray(b["time"], np.float64)[:end]
        spans.append((float(t[-1]) if end else 0.0, why, e))
        for k in worst:
            d = np.max(np.abs(np.asarray(a[k])[:end] - np.asarray(b[k])[:end]), axis=-1) if end else np.zeros(0)
            if d.size:
                r = d / (tol[k] + tol[f"{k}_per_s"] * t)
                i = int(np.argmax(r))
                worst[k] = max(worst[k], (float(r[i]), float(d[i]), float(t[i])))
        if why == "contacts":  # past a discrete divergence the outcomes need not agree: reported only
            after.append(f"s{e} (MJX {'stands' if logged_alive[e] else f'falls at {logged_fall[e]:.3f} s'}, native "
                         f"{'stands' if alive[e] else f'falls at {fall_time[e]:.3f} s'})")  # fmt: skip
        else:
            judged.append(e)
    total = float(np.asarray(logged_traj[0]["time"])[-1])
    short = min(spans)
    whys = {w: sum(1 for x in spans if x[1] == w) for w in ("end", "fall", "contacts")}
    where = (f"compared 0-{short[0]:.2f} s of {total:.2f} s in s{short[2]} (shortest: until {short[1]}), "
             f"{len(spans)} scenario(s) ending at: " + ", ".join(f"{w} {n}" for w, n in whys.items() if n))  # fmt: skip
    j = np.array(judged, int)
    same = bool(np.array_equal(alive[j], logged_alive[j]))
    skipped = f"; not compared after the contacts differ: {', '.join(after[:4])}" + (" ..." if len(after) > 4 else "")
    checks = [("fall outcome", same, f"alive {alive[j].tolist()}, logged {logged_alive[j].tolist()} in "
                    f"{len(j)} scenario(s) compared to their fall or end" + (skipped if after else ""))]  # fmt: skip
    fell = j[~alive[j] | ~logged_alive[j]]
    dfall = float(np.max(np.abs(fall_time[fell] - logged_fall[fell]))) if fell.size else 0.0
    checks.append(("fall time", dfall <= tol["fall_time"], f"max diff {dfall:.3g} s over {fell.size} "
                        f"compared fall(s) (tolerance {tol['fall_time']} s)"))  # fmt: skip
    for k, (r, d, t) in worst.items():
        checks.append((k, r <= 1.0, f"max diff {d:.3g} at {t:.2f} s (tolerance {tol[k]} + {tol[f'{k}_per_s']}"
                            f"/s x t); {where}"))  # fmt: skip
    return checks


PARTING = 1e-3  # m: two simulators of one episode "part" where a body point differs by more than this


def first_parting(m, a_qpos: np.ndarray, b_qpos: np.ndarray, limit: float = PARTING) -> tuple[int | None, float]:
    """(first frame where any site of the model (ankles, knees, hip, head) differs by more than
    `limit` metres between the qpos frames a and b (F, nq), or None; the largest site difference
    up to there). The sites are the body's points, so angles count by the distance they move them."""
    import mujoco  # the native model's kinematics; mujoco is imported by whoever holds `m`

    da, db = mujoco.MjData(m), mujoco.MjData(m)
    worst = 0.0
    for f in range(min(len(a_qpos), len(b_qpos))):
        da.qpos[:], db.qpos[:] = a_qpos[f], b_qpos[f]
        mujoco.mj_kinematics(m, da)
        mujoco.mj_kinematics(m, db)
        d = float(np.max(np.abs(da.site_xpos - db.site_xpos)))
        if d > limit:
            return f, max(worst, d)
        worst = max(worst, d)
    return None, worst
