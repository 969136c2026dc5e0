"""`--help` is quick: no subcommand's help imports JAX or MuJoCo; importing the package arranges
(without importing them) what must happen when mujoco is first imported: the MUJOCO_GL check,
MJX's unrolled Cholesky, and MuJoCo's warnings on stderr, never in a MUJOCO_LOG.TXT."""

import json
import os
import subprocess
import sys

from mjx_biped.cli.common import LOG_NAME
from mjx_biped.cli.main import commands

HELP_ALL = """
import json, sys
from mjx_biped.cli.main import commands, main
seen = {}
for name in sorted(commands()):
    try:
        main([name, "--help"])
        code = None
    except SystemExit as e:
        code = e.code
    seen[name] = [code, "jax" in sys.modules, "mujoco" in sys.modules]
print(json.dumps(seen))
"""


def _python(code: str, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env={**os.environ, **env}
    )


def test_every_subcommand_help_imports_neither_jax_nor_mujoco():
    done = _python(HELP_ALL)
    assert done.returncode == 0, done.stderr[-800:]
    seen = json.loads(done.stdout.strip().splitlines()[-1])
    assert sorted(seen) == sorted(commands()) and len(seen) >= 9
    for name, (code, jax_in, mujoco_in) in seen.items():
        assert code == 0, name
        assert not jax_in, f"`{name} --help` imported jax"
        assert not mujoco_in, f"`{name} --help` imported mujoco"


def test_help_log_name_is_the_log_packages():
    from mjx_biped.log import LOG_NAME as logged

    assert LOG_NAME == logged


def test_mujoco_imported_later_is_still_guarded():
    """A module that imports mujoco.mjx after the package (not through mjx_biped.sim): the MUJOCO_GL
    check ran (a bad value disabled rendering, restored for children), MJX's Cholesky is unrolled,
    and mujoco's loader is its own."""
    code = (
        "import os, sys, mjx_biped; from mjx_biped import gl; assert 'mujoco' not in sys.modules\n"
        "import mujoco.mjx, jax.scipy.linalg as jsl\n"
        "print(gl.PROBLEM); print(os.environ['MUJOCO_GL']); print(jsl.cho_factor.__module__)\n"
        "print(type(mujoco.__spec__.loader).__name__)"
    )
    done = _python(code, MUJOCO_GL="no-such-gl")
    assert done.returncode == 0, done.stderr[-800:]
    problem, gl_env, cho, loader = done.stdout.strip().splitlines()[-4:]
    assert problem.startswith("MUJOCO_GL='no-such-gl' is not a backend")
    assert gl_env == "no-such-gl"
    assert cho == "mjx_biped.sim.small_linalg"
    assert loader != "_GuardedLoader"


DIVERGE = """
import numpy as np
from mjx_biped.sim import controllers as ctl, disturbance, model, native
from mjx_biped.sim.episode import EpisodeConfig, broadcast
bcfg = model.BipedConfig(motor_limit=float("inf"))  # unlimited motors and huge gains: BADQACC
c, p = broadcast(ctl.stack([ctl.pd(1e9, 1e7)] * 3), disturbance.impulse_sweep([20.0] * 3, start=0.05))
off = dict(min_hip_height=-np.inf, max_hip_height=np.inf, max_pitch=np.inf, min_body_height=-np.inf,
           max_flight_time=np.inf)
r = native.rollout(model.native_model(bcfg), bcfg, c, p, EpisodeConfig(duration=0.1, **off), nthread=2)
print("diverged", r.diverged.tolist())
"""


def test_a_diverging_native_run_leaves_no_mujoco_log_in_the_current_directory(tmp_path):
    """Native MuJoCo writes MUJOCO_LOG.TXT into the current directory on a warning (and prints it on
    stdout) unless a handler is installed: the package installs one, each kind once on stderr."""
    done = subprocess.run([sys.executable, "-c", DIVERGE], capture_output=True, text=True, timeout=300, cwd=tmp_path,
                          env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})  # fmt: skip
    assert done.returncode == 0, done.stderr[-800:]
    assert done.stdout.strip() == "diverged [True, True, True]"  # stdout: no MuJoCo warning
    assert list(tmp_path.iterdir()) == []
    warned = [line for line in done.stderr.splitlines() if line.startswith("mujoco warning")]
    assert any("QACC" in line for line in warned) and len(warned) == len(set(w.split(" Time")[0] for w in warned))
