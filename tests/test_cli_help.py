"""`--help` is quick: no subcommand's help imports JAX or MuJoCo; importing the package arranges
(without importing them) what must happen when mujoco is first imported."""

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
