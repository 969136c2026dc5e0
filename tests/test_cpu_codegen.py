"""XLA:CPU's code generation pinned before JAX starts (mjx_biped.cpu_codegen): what is added to
XLA_FLAGS, what a user's own flags keep, what a run records, and that the setting decides the bits."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import e2e_configs
import pytest
import suite_codegen

from mjx_biped import cpu_codegen, provenance

ROOT = Path(__file__).parent.parent
PIN = "--xla_cpu_max_isa=AVX2 --xla_cpu_experimental_ynn_fusion_type="


@pytest.fixture
def saved_state():
    before = dict(cpu_codegen._state)
    yield
    cpu_codegen._state.clear()
    cpu_codegen._state.update(before)


def test_the_pin_is_added_to_the_users_flags_and_keeps_theirs(saved_state):
    env = {}
    s = cpu_codegen.pin(env, machine="x86_64")
    assert env["XLA_FLAGS"] == PIN and env["ONEDNN_MAX_CPU_ISA"] == "AVX2"
    assert s["cpu_isa"] == "AVX2" and s["ynn_fusions"] == "off" and s["onednn_isa"] == "AVX2"
    assert s["pinned_by"] == "mjx-biped"
    child = dict(env)  # a child process inherits the environment: the pin is still ours
    assert cpu_codegen.pin(child, machine="x86_64") == s and child == env
    env = {"XLA_FLAGS": "--xla_force_host_platform_device_count=4 --xla_cpu_max_isa=SSE4_2"}
    s = cpu_codegen.pin(env, machine="x86_64")
    assert env["XLA_FLAGS"] == (
        "--xla_force_host_platform_device_count=4 --xla_cpu_max_isa=SSE4_2 --xla_cpu_experimental_ynn_fusion_type="
    )
    assert s["cpu_isa"] == "SSE4_2" and s["pinned_by"] == "mjx-biped and user"
    env = {"XLA_FLAGS": "--xla_cpu_max_isa=AVX512 --xla_cpu_experimental_ynn_fusion_type=dot",
           "DNNL_MAX_CPU_ISA": "AVX512_CORE"}  # fmt: skip
    s = cpu_codegen.pin(env, machine="x86_64")
    assert env["XLA_FLAGS"] == "--xla_cpu_max_isa=AVX512 --xla_cpu_experimental_ynn_fusion_type=dot"
    assert "ONEDNN_MAX_CPU_ISA" not in env  # oneDNN's older name is theirs too
    assert s["cpu_isa"] == "AVX512" and s["ynn_fusions"] == "on" and s["onednn_isa"] == "AVX512_CORE"
    assert s["pinned_by"] == "user"


def test_nothing_is_pinned_off_x86(saved_state):
    env = {"XLA_FLAGS": "--xla_force_host_platform_device_count=2"}
    s = cpu_codegen.pin(env, machine="aarch64")
    assert env == {"XLA_FLAGS": "--xla_force_host_platform_device_count=2"}
    assert (
        s["cpu_isa"] == "host"
        and s["onednn_isa"] == "host"
        and s["pinned_by"].startswith("none")
        and s["machine"] == "aarch64"
    )


def test_a_pin_after_jax_started_is_recorded_as_not_in_effect(saved_state, monkeypatch):
    monkeypatch.setattr(cpu_codegen, "_backends_started", lambda: True)
    assert cpu_codegen.pin({}, machine="x86_64")["effective"].startswith("no: JAX's backends started")


def test_this_process_runs_pinned():
    """conftest imports mjx_biped before any JAX backend starts: the suite runs the pin users run, with the
    emitters tests/suite_codegen.py chose, and records them."""
    s = cpu_codegen.setting()
    if s["machine"] not in cpu_codegen.X86:
        pytest.skip("not x86-64: nothing is pinned")
    assert s["effective"] == "yes" and s["cpu_isa"].startswith("AVX2") and s["ynn_fusions"] == "off"
    assert "--xla_cpu_max_isa=AVX2" in os.environ["XLA_FLAGS"] and os.environ["ONEDNN_MAX_CPU_ISA"] == "AVX2"
    emitters = {"classic": "off", "shipped": "on"}[os.environ[suite_codegen.VARIABLE]]
    b = provenance.bits()
    want = {"cpu_isa": s["cpu_isa"], "cpu_ynn_fusions": "off", "cpu_fusion_emitters": emitters,
            "cpu_onednn_isa": "AVX2", "cpu_pin_effective": "yes"}  # fmt: skip
    assert {k: b[k] for k in want} == want


def test_the_emitters_are_read_from_xla_flags_and_a_record_without_them_ran_the_default(saved_state):
    assert suite_codegen.CLASSIC.partition("=")[0] == cpu_codegen.EMITTERS_FLAG
    for flags, want in [("", "on"), (suite_codegen.CLASSIC, "off"), (f"{cpu_codegen.EMITTERS_FLAG}=0", "off"),
                        (f"{cpu_codegen.EMITTERS_FLAG}=true", "on"), (cpu_codegen.EMITTERS_FLAG, "on")]:  # fmt: skip
        assert cpu_codegen.pin({"XLA_FLAGS": flags}, machine="x86_64")["fusion_emitters"] == want, flags
    old = {k: v for k, v in provenance.bits().items() if k != "cpu_fusion_emitters"}  # a log of before the key
    assert provenance.with_defaults(old)["cpu_fusion_emitters"] == "on"
    assert provenance.differences(old, {**old, "cpu_fusion_emitters": "on"}) == []
    assert provenance.differences(old, {**old, "cpu_fusion_emitters": "off"}) == ["cpu_fusion_emitters: on -> off"]
    assert provenance.with_defaults({}) == {}  # a log that records no setting at all stays one


_STEPS = r"""
import hashlib, json, sys
import jax, jax.numpy as jnp, numpy as np
from mjx_biped import provenance
out = {"bits": provenance.bits()}
if "dot-only" not in sys.argv:  # 20 MJX steps from standing with a kick into the floor: one small program
    from mujoco import mjx
    from mjx_biped.sim import model
    mx = model.load(model.BipedConfig()).mx
    kick = jnp.asarray([0.3, -0.2, 0.1, 0.3, -0.2, 0.1, 0.05], jnp.float32)
    d = jax.jit(lambda: mjx.make_data(mx).replace(qvel=kick))()
    step = jax.jit(lambda d: mjx.step(mx, d))
    for _ in range(20):
        d = step(d)
    leaves = (d.time, d.qpos, d.qvel, d.qacc)
    out["digest"] = hashlib.sha256(b"".join(np.asarray(a).tobytes() for a in leaves)).hexdigest()[:16]
a = jnp.asarray(np.random.default_rng(0).standard_normal((7, 7)), jnp.float32)
out["dot"] = hashlib.sha256(np.asarray(jax.jit(jnp.matmul)(a, a)).tobytes()).hexdigest()[:16]  # unfused: oneDNN
print("RESULT " + json.dumps(out))
"""
PROBE = e2e_configs.SESSION_CACHE + _STEPS


# A probe's environment without the session's compile cache: it compiles its step itself.
NO_CACHE = {"MJX_BIPED_TEST_SESSION_CACHE": None, "JAX_COMPILATION_CACHE_DIR": None}


def _probes(*settings: tuple[str | None, dict[str, str | None], bool]) -> list[dict]:
    """PROBE's result under each (XLA_FLAGS or None, extra environment (None: unset), whether it runs the
    steps), the processes run side by side; XLA's compile cache is the test session's (a program
    compiled under the same flags is loaded) unless the extra environment unsets it (`NO_CACHE`)."""
    procs = []
    for flags, extra, steps in settings:
        env = {k: v for k, v in os.environ.items() if k not in ("XLA_FLAGS", "ONEDNN_MAX_CPU_ISA", cpu_codegen.MARK)}
        if flags is not None:
            env["XLA_FLAGS"] = flags
        for k, v in extra.items():
            if v is None:
                env.pop(k, None)
            else:
                env[k] = v
        env.update(JAX_PLATFORMS="cpu", PYTHONPATH=str(ROOT))
        args = [] if steps else ["dot-only"]
        procs.append(subprocess.Popen([sys.executable, "-c", PROBE, *args], env=env, stdout=subprocess.PIPE,
                                      stderr=subprocess.PIPE, text=True))  # fmt: skip
    out = []
    for p in procs:
        stdout, stderr = p.communicate(timeout=600)
        assert p.returncode == 0, stderr[-2000:]
        out.append(suite_codegen.result(stdout))
    return out


@pytest.mark.skipif(cpu_codegen.setting()["machine"] not in cpu_codegen.X86, reason="the pin is x86-64's")
def test_the_instruction_set_decides_the_bits_and_the_pin_fixes_it():
    """The same MJX steps under the pin (set by mjx_biped, or the same settings by hand) and under
    other instruction sets: XLA's SSE4_2 code (no FMA) gives another state, oneDNN's SSE4.1 kernels
    another product of the dots XLA leaves to it. Every probe compiles its step itself (one `mjx.step`,
    ~13 s; an episode's program, ~30 s, adds nothing here): the same settings by hand are the same XLA
    flags, so that process runs without the session's cache (it would load the pinned program), and its
    bits can differ from the pinned ones."""
    pinned, other, by_hand, onednn = _probes(
        (None, {}, True),
        ("--xla_cpu_max_isa=SSE4_2", {}, True),
        (PIN, {"ONEDNN_MAX_CPU_ISA": "AVX2", **NO_CACHE}, True),
        (None, {"ONEDNN_MAX_CPU_ISA": "SSE41"}, False),
    )
    assert (
        pinned["bits"]["cpu_isa"] == by_hand["bits"]["cpu_isa"] == "AVX2" and pinned["bits"]["cpu_onednn_isa"] == "AVX2"
    )
    assert pinned["digest"] == by_hand["digest"] and pinned["dot"] == by_hand["dot"]
    assert other["bits"]["cpu_isa"] == "SSE4_2" and other["digest"] != pinned["digest"]
    assert onednn["bits"]["cpu_onednn_isa"] == "SSE41" and onednn["dot"] != pinned["dot"]  # a dot: no steps


@pytest.mark.parametrize(
    "flags, expected",
    [("", "off"), ("--xla_gpu_deterministic_ops=true", "on"), ("--xla_gpu_deterministic_ops", "on"),
     ("--xla_gpu_deterministic_ops=true --xla_gpu_deterministic_ops=false", "off")],
)  # fmt: skip
def test_gpu_determinism_is_read_from_xla_flags(monkeypatch, flags, expected):
    monkeypatch.setenv("XLA_FLAGS", flags)
    assert provenance.gpu_deterministic_ops() == expected


def test_a_cpu_program_records_no_gpu_setting():
    gpu = set(provenance.GPU_KEYS)
    assert not gpu & set(provenance.bits()) and gpu <= set(provenance.BITS_KEYS)
