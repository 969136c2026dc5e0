"""The test suite's XLA:CPU code generation, chosen before JAX starts (tests/conftest.py).

Nearly all of the suite's time is XLA compiling MJX programs. XLA:CPU's classic emitters
(`--xla_cpu_use_fusion_emitters=false`, a flag of jaxlib 0.10.2 and 0.11.2) compile one in about 60 %
of the time of its fusion emitters, which mjx-biped ships with (XLA's default), and round some
operations differently: the same physics in other last bits (docs/perf-notes.md, "The suite under
XLA's classic emitters"). So the suite runs under the classic emitters. Its checks compare outcomes
with thresholds and tolerances, or two computations of one process with each other (a champion's
re-simulation with its evaluation, a resume with the run, a log with its replay, an early-exit
episode with the scanned one, a padded controller with the unpadded): those equalities then hold
under the classic emitters, and under the shipped ones only where `MJX_BIPED_TEST_CODEGEN=shipped
python3 -m pytest` (the whole suite under the shipped setting, 12 min 49 s on 2 cores) shows it. The
checks of shipped bits against committed files (a committed log replays bit for bit, the committed
setting is the shipped one), of the pin (tests/test_cpu_codegen.py's probes, which drop XLA_FLAGS)
and of sharded and distributed runs against one device (tests/test_sweep_run.py) run in child
processes under the shipped setting. Every other process the suite starts inherits the classic one.
"""

from __future__ import annotations

import shlex
from collections.abc import Mapping, MutableMapping

VARIABLE = "MJX_BIPED_TEST_CODEGEN"
CLASSIC = "--xla_cpu_use_fusion_emitters=false"  # `mjx_biped.cpu_codegen.EMITTERS_FLAG`, off


def _is_emitters_flag(token: str) -> bool:
    return token.partition("=")[0] == CLASSIC.partition("=")[0]


def choose(environ: MutableMapping[str, str]) -> str:
    """Add `CLASSIC` to `environ["XLA_FLAGS"]` unless `VARIABLE` says `shipped`; returns the choice.
    Before mjx_biped is imported (its pin records the setting) and before JAX starts a backend."""
    choice = environ.get(VARIABLE, "classic")
    if choice not in ("classic", "shipped"):
        raise SystemExit(f"{VARIABLE}={choice!r}: expected classic or shipped")
    environ[VARIABLE] = choice  # what the suite's tests and child processes read
    given = [t for t in shlex.split(environ.get("XLA_FLAGS", "")) if _is_emitters_flag(t)]
    if choice == "shipped" and given:
        raise SystemExit(f"{VARIABLE}=shipped, but XLA_FLAGS sets {given[-1]}: take it out")
    if choice == "classic" and CLASSIC not in given:
        environ["XLA_FLAGS"] = " ".join(filter(None, [environ.get("XLA_FLAGS", "").strip(), CLASSIC]))
    return choice


def shipped_env(environ: Mapping[str, str]) -> dict[str, str]:
    """`environ` for a child process that runs what users run: the emitters flag taken out."""
    env = dict(environ)
    flags = " ".join(t for t in shlex.split(env.get("XLA_FLAGS", "")) if not _is_emitters_flag(t))
    if flags:
        env["XLA_FLAGS"] = flags
    else:
        env.pop("XLA_FLAGS", None)
    env[VARIABLE] = "shipped"
    return env


def run_shipped(code: str, timeout: float = 600) -> dict:
    """Run `code` (which prints one line `RESULT <json>`) in a child Python under the shipped setting,
    with the test session's compile cache (programs of the shipped setting have keys of their own)."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    import e2e_configs

    root = Path(__file__).resolve().parents[1]
    env = shipped_env(os.environ)
    env.update(JAX_PLATFORMS="cpu", PYTHONPATH=os.pathsep.join([str(root), str(root / "tests")]))
    p = subprocess.run([sys.executable, "-c", e2e_configs.SESSION_CACHE + code], env=env, cwd=root,
                       capture_output=True, text=True, timeout=timeout)  # fmt: skip
    assert p.returncode == 0, p.stderr[-3000:]
    return result(p.stdout)


def result(stdout: str) -> dict:
    """The JSON of a child's `RESULT <json>` line."""
    import json

    return json.loads(next(ln for ln in stdout.splitlines() if ln.startswith("RESULT "))[7:])
