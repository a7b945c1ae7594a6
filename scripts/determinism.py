"""Do the fields give the same trials on other CPUs and BLAS kernels? Run by hand; writes docs/results/determinism.md.

Each variant runs the golden schedule (tests/fields/test_golden.py: every shipped model, variant and protocol
condition, two seeds) in a fresh process under environment settings that make this machine compute as another
would: OpenBLAS told to use another CPU's kernels (OPENBLAS_CORETYPE, which some machines set themselves), and
numpy told to leave its AVX-512 or AVX2 code paths unused (NPY_DISABLE_CPU_FEATURES: an AVX2-only or an SSE-only
x86-64). Each variant's final states and saccade events are compared with the plain run's: bit for bit, and the
largest difference of any unit. Never used by tests or CI, which must not set these variables.

    .venv/bin/python scripts/determinism.py            # prints the table, rewrites docs/results/determinism.md
"""

from __future__ import annotations

import os
import pickle
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from deixis_lab import provenance

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "docs" / "results" / "determinism.md"
VARIANTS = {
    "this machine as it is": {},
    "OpenBLAS as Haswell (AVX2)": {"OPENBLAS_CORETYPE": "Haswell"},
    "OpenBLAS as SkylakeX (AVX-512)": {"OPENBLAS_CORETYPE": "SkylakeX"},
    "OpenBLAS as Sandybridge (AVX)": {"OPENBLAS_CORETYPE": "Sandybridge"},
    "numpy without AVX-512, OpenBLAS as Haswell (an AVX2 machine)": {
        "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR", "OPENBLAS_CORETYPE": "Haswell"},
    "numpy without AVX2 or AVX-512, OpenBLAS as Nehalem (an SSE-only machine)": {
        "NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4 AVX512_ICL AVX512_SPR", "OPENBLAS_CORETYPE": "Nehalem"},
}

CHILD = r"""
import pickle, sys
sys.path.insert(0, "tests/fields")
import numpy as np
import test_golden as g
from deixis_fields.builder import build
from deixis_fields.simulator import Simulator
from deixis_fields.spec import ProtocolSpec
from deixis_fields.spec import ModelSpec
out = {}
for model_name, variant, proto_name in g._combinations():
    model, protocols = ModelSpec.load(model_name, variant=variant), ProtocolSpec.load(proto_name)
    eng = Simulator(build(model, saccade=protocols.saccade()), list(g.SEEDS), list(range(len(g.SEEDS))),
                    protocols.first_saccade)
    for name in protocols.names:
        cond = protocols.condition(name)
        eng.reseed(list(g.SEEDS), list(range(len(g.SEEDS))))
        for t in cond.change_steps():
            eng.set_stimuli(cond.active(t))
            eng.step(g.STAGE_STEPS)
        out[f"{model_name}@{variant}/{proto_name}:{name}"] = (eng.u.copy(), [(e.trial, e.onset, e.offset)
                                                               for e in eng.events])
out["full"] = g.compute()["full"]
pickle.dump(out, open(sys.argv[1], "wb"))
"""


def run(env: dict[str, str], path: Path) -> dict:
    full_env = {k: v for k, v in os.environ.items() if not k.startswith(("OPENBLAS_", "NPY_DISABLE"))}
    subprocess.run([sys.executable, "-c", CHILD, str(path)], cwd=ROOT, env={**full_env, **env}, check=True)
    with path.open("rb") as f:
        return pickle.load(f)


def main() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        runs = {name: run(env, Path(tmp) / f"{i}.pkl") for i, (name, env) in enumerate(VARIANTS.items())}
    base = runs[next(iter(VARIANTS))]
    keys = [k for k in base if k != "full"]
    rows = []
    for name, r in runs.items():
        same_bits = sum(np.array_equal(r[k][0], base[k][0]) for k in keys)
        same_events = sum(r[k][1] == base[k][1] for k in keys)
        full_events = all(r["full"][k]["onset"] == base["full"][k]["onset"]
                          and r["full"][k]["offset"] == base["full"][k]["offset"] for k in base["full"])
        diff = max(float(np.abs(r[k][0] - base[k][0]).max()) for k in keys)
        rows.append(f"| {name} | {same_bits} of {len(keys)} | {same_events} of {len(keys)} | "
                    f"{'same' if full_events else 'DIFFER'} | {diff:.2g} |")
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                            text=True).stdout.strip()
    cpu = provenance.cpu()
    flags = Path("/proc/cpuinfo").read_text()
    isa = "AVX-512" if " avx512f" in flags else "AVX2" if " avx2" in flags else "SSE"
    text = "\n".join([
        "# Determinism of the fields across CPU kernels",
        "",
        f"Written by `scripts/determinism.py` at commit {commit}, on {cpu} ({isa}, {os.cpu_count()} cores), "
        f"numpy {np.__version__}, Python {platform.python_version()}.",
        "",
        "Each row: the golden schedule (tests/fields/test_golden.py) in a fresh process under settings that",
        "make this machine compute as another would; compared with the plain run. States: the final `Simulator.u` of",
        "every (model, variant, protocol, condition), two trials each; events: every saccade's trial, onset and",
        "offset; full runs: the golden test's four first-saccade runs.",
        "",
        "| variant | states bit-identical | events identical | full runs' onsets and offsets | largest |Δu| |",
        "|---|---|---|---|---|",
        *rows,
        "",
        "Before (the golden test's own hashes, by hand, on the engine before it stopped using BLAS and numpy's exp;",
        "its commit is in this file's history): OpenBLAS as Haswell changed 30 of 153",
        "states (every IOWA one: its box stimuli were smoothed by np.convolve, whose inner products are BLAS dots);",
        "numpy without AVX-512 changed the kernels too (numpy's exp is dispatched by CPU). Now nothing the engine",
        "builds or steps goes through BLAS or numpy's exp; what an SSE-only machine (and, by the same token, ARM)",
        "still changes is numpy's SIMD tanh in the step, in the last bits, with every event the same: the golden",
        "test compares states within 1e-9 and events exactly.",
        "",
    ])
    OUT.write_text(text)
    sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
