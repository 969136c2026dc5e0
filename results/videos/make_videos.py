"""Standing videos: manual PD and a quickly evolved PD under the seed's push (results/replay.md).

    MUJOCO_GL=egl python results/videos/make_videos.py

Writes two small champion logs by driving ChampionLogger directly (no `evolve` run):
  manual_pd.mcap   one generation: the seed's manual PD (Kp 1000, Kd 100 on every joint);
  evolved_pd.mcap  the best of each generation of a quick elitist search over the 6 PD
                   genes (Kp, Kd for ankle, knee, hip, both legs alike), scored with the
                   `standing` fitness under the seed's push (a push backwards is its mirror
                   image: the model is symmetric front to back);
then replays each from its file (`mjx-biped replay`, MJX and native) and renders it to GIF.
"""

import os
import subprocess
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import jax  # noqa: E402
import numpy as np  # noqa: E402

from fitness.base import get as get_fitness  # noqa: E402
from mjx_biped.log import ChampionLogger  # noqa: E402
from mjx_biped.problem import evaluate  # noqa: E402
from mjx_biped.problem.champion import ChampionRecord, RunSpec  # noqa: E402
from mjx_biped.sim import controllers as ctl  # noqa: E402
from mjx_biped.sim import disturbance, model  # noqa: E402
from mjx_biped.sim.episode import EpisodeConfig  # noqa: E402

HERE = Path(__file__).parent
GENES = ("kp_ankle", "kp_knee", "kp_hip", "kd_ankle", "kd_knee", "kd_hip")
LOW, HIGH = np.log([10, 10, 10, 1, 1, 1]), np.log([5000, 5000, 5000, 300, 300, 300])
SEED, POP, GENERATIONS, ELITE = 0, 32, 8, 8


def spec_for(name: str) -> RunSpec:
    force = np.array([[disturbance.SEED_FORCE]])  # 20 N s for 1 ms
    scen = disturbance.push(force, np.ones_like(force), np.full_like(force, disturbance.SEED_LENGTH))  # at 1 s
    objective = evaluate.Objective(EpisodeConfig(duration=3.0), get_fitness("standing"))
    return RunSpec(name, SEED, model.BipedConfig(), objective, scen, "pd", {}, GENES)


def controller(genome: np.ndarray):
    return ctl.pd(genome[:3], genome[3:])


def record(g, genome, fit, terms, metrics, i, best_ever, fits) -> ChampionRecord:
    return ChampionRecord(
        generation=g,
        genome=np.asarray(genome, np.float32),
        controller=jax.device_get(controller(genome)),
        fitness=float(fit[i]),
        terms={k: float(v[i]) for k, v in terms.items()},
        metrics={k: np.asarray(getattr(metrics, k))[i] for k in metrics.__dataclass_fields__},
        best_ever_fitness=float(best_ever),
        stats={"fitness_best": float(fit[i]), "fitness_mean": float(np.mean(fits)), "fitness_std": float(np.std(fits))},
    )


def log_run(path: Path, spec: RunSpec, generations) -> None:
    if path.exists():
        path.unlink()
    with ChampionLogger(path) as lg:
        lg.start(spec, model.mjcf(spec.biped), f"# written by {Path(__file__).name}\n", {"script": __file__})
        for rec in generations:
            lg.generation(rec)
            print(f"{path.name}: generation {rec.generation} fitness {rec.fitness:.6f}", flush=True)


def manual(biped, spec):
    g = np.array([1000.0] * 3 + [100.0] * 3)
    fit, terms, m = jax.device_get(
        evaluate.score_jit(biped, ctl.stack([controller(g)]), spec.scenarios, spec.objective)
    )
    yield record(0, g, fit, terms, m, 0, fit[0], fit)


def search(biped, spec):
    """Elitist search in log-gain space: keep the best ELITE, mutate them to refill the population."""
    rng = np.random.default_rng(SEED)
    logs = rng.uniform(LOW, HIGH, (POP, 6))
    logs[0] = np.log([1000.0] * 3 + [100.0] * 3)  # start from the manual PD too
    best_ever = -np.inf
    for g in range(GENERATIONS):
        genomes = np.exp(logs)
        pop = ctl.stack([controller(x) for x in genomes])
        fit, terms, m = jax.device_get(evaluate.score_jit(biped, pop, spec.scenarios, spec.objective))
        fit = np.where(np.isfinite(fit), fit, -np.inf)
        order = np.argsort(-fit, kind="stable")
        best_ever = max(best_ever, float(fit[order[0]]))
        yield record(g, genomes[order[0]], fit, terms, m, order[0], best_ever, fit[np.isfinite(fit)])
        elite = logs[order[:ELITE]]
        children = elite[rng.integers(0, ELITE, POP - ELITE)] + rng.normal(0, 0.25, (POP - ELITE, 6))
        logs = np.concatenate([elite, np.clip(children, LOW, HIGH)])


def main() -> None:
    biped = model.load(model.BipedConfig())
    runs = {"manual_pd": manual, "evolved_pd": search}
    for name, make in runs.items():
        spec = spec_for(name)
        log_run(HERE / f"{name}.mcap", spec, make(biped, spec))
    mjx = [sys.executable, "-m", "mjx_biped.cli.main"]
    for name in runs:
        mcap, gif = HERE / f"{name}.mcap", HERE / f"{name}_push.gif"
        for backend in ("mjx", "native"):
            subprocess.run([*mjx, "replay", str(mcap), "--backend", backend], check=True)
        subprocess.run([*mjx, "replay", str(mcap), "--render", str(gif), "--plot", str(HERE / f"{name}_joints.png")],
                       check=True)  # fmt: skip
    subprocess.run([*mjx, "plot", str(HERE / "evolved_pd.mcap"), "--out", str(HERE)], check=True)
    for dup in HERE.glob("joints_g*_s0.png"):  # the same plot as evolved_pd_joints.png
        dup.unlink()
    (HERE / "fitness_generations.png").replace(HERE / "evolved_pd_fitness.png")  # plot never writes fitness.png


if __name__ == "__main__":
    main()
