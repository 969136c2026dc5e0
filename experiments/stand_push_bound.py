"""How large a push can the standing biped take? A probe beside issue 21's standing target (60 N s both
ways), outside every controller space the GA searches.

For each impulse (1 ms on the torso at 1 s, forwards or backwards) the cross-entropy method searches an
open-loop torque profile added to a PD: 10 windows from the push on (0.1 s each, --window-s; float32
durations make each one step longer), a constant torque per joint and window (both legs apart: 60
numbers, knee and hip within +-600 N m), on the model and episode of experiments/stand_robust_pd.toml
(+-74 N m ankles, unlimited knee and hip motors, 3 s episodes), in native MuJoCo, from 4 perturbed
starts (the experiment's start noise about the settled start, fresh each generation; a profile scores
its worst start's). The best profile is then checked from 32 other perturbed starts over 6 s episodes.
--planted: a foot off the ground after the push (any step, sampled every step) ends the episode too.

What it shows is one-sided: a push that a profile survives is within the body's reach (a controller
that produced those torques would survive it); a push that no profile survives is not proved out of
reach (the profile class is narrow, and one open-loop profile must suit every start where a feedback
law would adapt), only not found. The PD under it: the CPU-scale robust champion's gains
(results/standing/stand_robust_pd_cpu), or --manual for the seed's Kp 1000, Kd 100.

    python3 experiments/stand_push_bound.py [--impulses 50 60 70 80] [--directions forward backward]
        [--planted] [--window-s 0.1] [--generations 40] [--out FILE]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import mujoco
import numpy as np

from mjx_biped.problem import experiment
from mjx_biped.sim import controllers as ctl
from mjx_biped.sim import disturbance, native, perturb
from mjx_biped.sim.model import native_model, site_ids
from mjx_biped.sim.settle import settled_qpos

ROOT = Path(__file__).resolve().parents[1]
WINDOWS, PUSH_AT = 10, 1.0
TRAIN_STARTS, CHECK_STARTS, CHECK_S = 4, 32, 6.0
LIMITS = np.array([74.0, 600.0, 600.0] * 2)  # ankle (its clip), knee, hip: per leg, [l then r] seed order


def _controllers(kp: np.ndarray, kd: np.ndarray, profiles: np.ndarray, window_s: float) -> ctl.Controller:
    """B time-switched controllers: the PD alone until the push, then W stages of `window_s` of PD + a
    constant torque each, then the PD for ever. profiles: (B, W, 6)."""
    b, w = profiles.shape[:2]
    one = ctl.pd(kp, kd)
    s = w + 2
    K = np.broadcast_to(np.asarray(one.K[0]), (b, s, 6, 12)).copy()
    bias = np.zeros((b, s, 6), np.float32)
    bias[:, 1 : 1 + w] = profiles
    duration = np.array([PUSH_AT] + [window_s] * w + [np.inf], np.float32)
    return ctl.Controller(K, np.zeros((b, s, 12), np.float32), bias, np.broadcast_to(duration, (b, s)).copy(),
                          np.zeros((b, s), np.float32), "time", -1)  # fmt: skip


def _standing(res: native.NativeResult, planted: bool) -> tuple[np.ndarray, np.ndarray]:
    """(stood to the end, time standing): planted, a foot off the ground after the push (a recorded frame
    with it unloaded) ends it too, so the probe asks what the body survives without a step."""
    t, stood = res.fall_time, res.alive & ~res.diverged
    if planted:
        off = ~np.all(res.contacts, axis=2) & (res.time >= PUSH_AT)[None]  # (B, F): before it, settling
        lift = np.where(off.any(axis=1), res.time[np.argmax(off, axis=1)], np.inf)
        t, stood = np.minimum(t, lift), stood & ~off.any(axis=1)
    return stood, t


def _score(res: native.NativeResult, k: int, planted: bool) -> tuple[np.ndarray, np.ndarray]:
    """Per candidate, its worst start's (time standing, survivors ranked further by how still they end),
    and whether it stood from every start."""
    stood, t = _standing(res, planted)
    f = t + np.where(stood, 1.0 / (1.0 + np.linalg.norm(res.qvel[:, -1], axis=1)), 0.0)
    return f.reshape(-1, k).min(axis=1), stood.reshape(-1, k).all(axis=1)


def _run(model, bcfg, cfg, kp, kd, profiles, window_s, impulse, starts):
    """Every profile from every start (profile-major), one batch."""
    (q, v), k = starts, starts[0].shape[0]
    x = np.repeat(profiles, k, axis=0)
    pushes = disturbance.impulse_sweep(np.full(x.shape[0], impulse), start=PUSH_AT)
    q0, v0 = np.tile(q, (len(profiles), 1)), np.tile(v, (len(profiles), 1))
    return native.rollout(model, bcfg, _controllers(kp, kd, x, window_s), pushes, cfg, qpos0=q0, qvel0=v0)


def _check(model, bcfg, cfg, kp, kd, profile, window_s, impulse, starts, planted):
    """(result, stood, time standing) of one profile from every start of a check, CHECK_S long."""
    res = _run(model, bcfg, dataclasses.replace(cfg, duration=CHECK_S), kp, kd, profile[None], window_s, impulse,
               starts)  # fmt: skip
    return (res, *_standing(res, planted))


def _motion(model, res: native.NativeResult, stood: np.ndarray) -> str:
    """Medians over the starts that stood: how far each foot travels, the share of frames after the push
    with a foot off the ground, the lowest hip, the largest torso pitch and knee angle, the end speed."""
    m, _ = native.with_touch(model)
    ids, d = site_ids(m), mujoco.MjData(m)
    rows = []
    for q, c, v in zip(res.qpos[stood], res.contacts[stood], res.qvel[stood], strict=True):
        xs = []
        for frame in q:
            d.qpos[:] = frame
            mujoco.mj_kinematics(m, d)
            xs.append([d.site_xpos[ids["ankle_l"], 0], d.site_xpos[ids["ankle_r"], 0], d.site_xpos[ids["hip"], 2]])
        xs = np.array(xs)
        after = res.time >= PUSH_AT
        rows.append([np.ptp(xs[:, :2], axis=0).max(), np.mean(~np.all(c[after], axis=1)), xs[:, 2].min(),
                     np.abs(q[:, 2]).max(), np.abs(q[:, [4, 6]]).max(), np.linalg.norm(v[-1])])  # fmt: skip
    if not rows:
        return "none stood"
    f = np.median(np.array(rows), axis=0)
    return (
        f"feet travel {f[0]:.2f} m, a foot off the ground {f[1]:.0%} of the time after the push, hip "
        f"above {f[2]:.2f} m, pitch within {f[3]:.2f} rad, knees within {f[4]:.2f} rad, end speed {f[5]:.3f}"
    )


def search(
    model,
    bcfg,
    cfg,
    noise,
    kp,
    kd,
    window_s: float,
    impulse: float,
    generations: int,
    pop: int,
    seed: tuple[int, int],
    planted: bool,
) -> dict:
    rng = np.random.default_rng(seed)
    base = settled_qpos(model)
    mean, sd = np.zeros((WINDOWS, 6)), np.broadcast_to(0.3 * LIMITS, (WINDOWS, 6)).copy()
    best, pd_alone = (-np.inf, None, False), None
    for g in range(generations):
        starts = perturb.draw(base, noise, TRAIN_STARTS, (*seed, g))
        x = mean + sd * rng.standard_normal((pop, WINDOWS, 6))
        x[0] = mean if g else 0.0  # the mean rides along (generation 0: the PD alone)
        x = np.clip(x, -LIMITS, LIMITS).astype(np.float32)
        f, all_stood = _score(_run(model, bcfg, cfg, kp, kd, x, window_s, impulse, starts), TRAIN_STARTS, planted)
        pd_alone = bool(all_stood[0]) if g == 0 else pd_alone
        if f.max() > best[0]:
            best = (float(f.max()), x[int(np.argmax(f))].copy(), bool(all_stood[int(np.argmax(f))]))
        elite = x[np.argsort(-f)[: pop // 8]]
        mean, sd = elite.mean(axis=0), 0.8 * sd + 0.2 * elite.std(axis=0) + 1e-3 * LIMITS
        if best[2] and g >= 10:  # one generation's training starts all stood: the check says how well
            break
    _, stood, t = _check(model, bcfg, cfg, kp, kd, best[1], window_s, impulse,
                         perturb.draw(base, noise, CHECK_STARTS, seed), planted)  # fmt: skip
    return {"impulse_Ns": impulse, "trained_all_stand": best[2], "pd_alone_stands": pd_alone,
            "check_stand_share": float(stood.mean()), "check_median_fall_s": float(np.median(t)),
            "generations": g + 1, "profile": best[1].tolist()}  # fmt: skip


def check_file(path: Path, model, exp, cfg, kp, kd) -> int:
    """Each row's profile of an --out file from CHECK_STARTS perturbed starts of a stream no search draws,
    and what the starts that stood do (`_motion`, frames every 10 ms at most)."""
    doc = json.loads(path.read_text())
    check_cfg = dataclasses.replace(cfg, record_every=1 if doc["planted"] else 10)
    base = settled_qpos(model)
    for r in doc["rows"]:
        j = r["impulse_Ns"]
        if "profile" not in r:
            print(f"{r['direction']:8s} {abs(j):5.1f} N s: no profile kept", flush=True)
            continue
        starts = perturb.draw(base, exp.start_noise, CHECK_STARTS, (round(abs(j) * 10), int(j < 0), 7))
        profile = np.asarray(r["profile"], np.float32)
        res, stood, t = _check(model, exp.biped, check_cfg, kp, kd, profile, doc["window_s"], j, starts,
                               doc["planted"])  # fmt: skip
        print(f"{r['direction']:8s} {abs(j):5.1f} N s: {stood.mean():.0%} of {CHECK_STARTS} new starts stand "
              f"{CHECK_S:g} s (median {np.median(t):.2f} s); {_motion(model, res, stood)}", flush=True)  # fmt: skip
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--impulses", type=float, nargs="+", default=[50.0, 60.0, 70.0, 80.0])
    p.add_argument("--generations", type=int, default=40, choices=range(1, 10001), metavar="N")
    p.add_argument("--directions", nargs="+", choices=("forward", "backward"), default=["forward", "backward"])
    p.add_argument("--population", type=int, default=64)
    p.add_argument("--manual", action="store_true", help="the seed's manual PD under the profile")
    p.add_argument("--window-s", type=float, default=0.1, help=f"each of the profile's {WINDOWS} windows, s")
    p.add_argument("--planted", action="store_true", help="a foot off the ground ends the episode: no steps")
    p.add_argument("--out", type=Path)
    p.add_argument("--check", type=Path, metavar="JSON",
                   help="no search: each row's profile of an --out file from 32 new perturbed starts")  # fmt: skip
    a = p.parse_args(argv)
    exp = experiment.load(ROOT / "experiments" / "stand_robust_pd.toml")
    cfg = dataclasses.replace(exp.objective.episode, record_every=1 if a.planted else 100)
    model = native_model(exp.biped)
    if a.manual:
        kp, kd, base = 1000.0, 100.0, "manual PD (Kp 1000, Kd 100)"
    else:
        g = json.loads((ROOT / "results" / "standing" / "stand_robust_pd_cpu" / "champion.json").read_text())["genome"]
        kp, kd, base = np.array(g[:3]), np.array(g[3:]), "robust CPU champion"
    if a.check:
        return check_file(a.check, model, exp, cfg, kp, kd)
    rows = []
    for sign, way in [(1.0, "forward"), (-1.0, "backward")]:
        if way not in a.directions:
            continue
        for j in a.impulses:
            t0 = time.time()
            r = search(model, exp.biped, cfg, exp.start_noise, kp, kd, a.window_s, sign * j, a.generations,
                       a.population, seed=(round(j * 10), int(sign < 0)), planted=a.planted)  # fmt: skip
            r.update(direction=way, wall_s=round(time.time() - t0, 1))
            rows.append(r)
            print(f"{way:8s} {j:5.1f} N s: {r['check_stand_share']:.0%} of {CHECK_STARTS} fresh starts stand "
                  f"{CHECK_S:g} s (median fall {r['check_median_fall_s']:.2f} s); training starts "
                  f"{'all stand' if r['trained_all_stand'] else 'not all stand'}; the PD alone "
                  f"{'stands' if r['pd_alone_stands'] else 'falls'}; {r['generations']} generations, {r['wall_s']} s",
                  flush=True)  # fmt: skip
    if a.out:
        doc = {"base": base, "planted": a.planted, "windows": WINDOWS, "window_s": a.window_s, "rows": rows,
               "train_starts": TRAIN_STARTS, "check_starts": CHECK_STARTS, "check_s": CHECK_S}  # fmt: skip
        a.out.write_text(json.dumps(doc, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
