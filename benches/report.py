#!/usr/bin/env python3
"""Writes results/bench/README.md from a criterion run: the machine, the command, the versions,
and every bench's median throughput, with the ratios the performance targets are stated in
(batch vs per-sample inference, states/s against an estimated FMA peak).

Usage: python3 benches/report.py [CRITERION_DIR] [OUT]   (defaults: target/criterion,
results/bench/README.md). Run `cargo bench -- --quick` (or a full `cargo bench`) first. With
QAVOID_BIN set to a release binary, it also times `reproduce fig7 --fresh` and
`reproduce all --fresh` (into a temporary folder and cache) for the wall-clock targets. When results/bench/reference.json exists (written by
benches/reference.py: the same computations with NumPy and JAX on one core of the same machine),
the README gains a section with those numbers and qavoid's ratios against them, and the targets
stated as such ratios; without it, both are left out (QAVOID_BENCH_REFERENCE names another file).
Measure both under like load: the reference numbers are only as comparable as the moments they
were taken at.
"""

import json
import os
import platform
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CRIT = Path(sys.argv[1] if len(sys.argv) > 1 else "target/criterion")
OUT = Path(sys.argv[2] if len(sys.argv) > 2 else "results/bench/README.md")
COMMAND = os.environ.get("QAVOID_BENCH_COMMAND", "cargo bench -- --quick")
REFERENCE = Path(os.environ.get("QAVOID_BENCH_REFERENCE", Path(__file__).resolve().parent.parent / "results/bench/reference.json"))

# Multiply-adds per state of a one-hidden-layer network: inputs·hidden + hidden·outputs.
SHAPES = {"7-18-7": 7 * 18 + 18 * 7, "3-10-3": 3 * 10 + 10 * 3}


def load():
    """{full_id: (median ns per iteration, elements per iteration)}."""
    out = {}
    for bench in CRIT.rglob("new/benchmark.json"):
        meta = json.loads(bench.read_text())
        est = json.loads((bench.parent / "estimates.json").read_text())
        elements = (meta.get("throughput") or {}).get("Elements", 1)
        out[meta["full_id"]] = (est["median"]["point_estimate"], elements)
    return out


def rate(r):
    ns, n = r
    return n / ns * 1e9


def fmt(x):
    for unit, scale in (("G", 1e9), ("M", 1e6), ("K", 1e3)):
        if x >= scale:
            return f"{x / scale:.3g} {unit}"
    return f"{x:.3g}"


def times(x):
    """A ratio as "75×" or "0.9×"."""
    return f"{x:.0f}×" if x >= 10 else f"{x:.1f}×"


def sh(*cmd):
    try:
        return subprocess.run(cmd, capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def cpu():
    info = Path("/proc/cpuinfo").read_text() if Path("/proc/cpuinfo").exists() else ""
    name = re.search(r"model name\s*:\s*(.*)", info)
    mhz = re.search(r"cpu MHz\s*:\s*([\d.]+)", info)
    flags = re.search(r"flags\s*:\s*(.*)", info)
    flags = flags.group(1).split() if flags else []
    return (
        name.group(1) if name else platform.processor(),
        float(mhz.group(1)) if mhz else None,
        "avx512f" in flags,
        "fma" in flags,
        os.cpu_count(),
    )


def lock_version(crate):
    lock = Path("Cargo.lock").read_text()
    m = re.search(r'name = "%s"\nversion = "([^"]+)"' % re.escape(crate), lock)
    return m.group(1) if m else "?"


def main():
    r = load()
    if not r:
        sys.exit(f"no criterion results under {CRIT}: run `cargo bench -- --quick` first")
    name, mhz, avx512, fma, cores = cpu()
    lanes = 16 if avx512 else 8
    # Two FMA ports per core assumed (Skylake-SP and later Xeons with AVX-512); f32 lanes.
    peak_flops = (mhz or 0) * 1e6 * lanes * 2 * 2
    lines = [
        "# Bench run",
        "",
        f"Command: `{COMMAND}`, then `python3 benches/report.py`. Single thread (criterion runs",
        "each bench on one thread). The machine is shared: numbers vary by tens of percent between",
        "runs; compare the ratios, measured side by side in the same run.",
        "",
        "| | |",
        "|---|---|",
        f"| CPU | {name}, {cores} cores, {mhz or '?'} MHz, AVX-512: {'yes' if avx512 else 'no'}, FMA: {'yes' if fma else 'no'} |",
        f"| OS | {platform.system()} {platform.release()} |",
        f"| rustc | {sh('rustc', '--version')} |",
        f"| qavoid | {lock_version('qavoid')} ({sh('git', 'rev-parse', '--short=12', 'HEAD')}) |",
        f"| faer / criterion | {lock_version('faer')} / {lock_version('criterion')} |",
        "",
        "## Batched Q inference (states/s)",
        "",
        "Per-sample is the f64 loop of one seed's learner (`mlp::forward_one`, compiled for the",
        "CPU's kernel and unrolled for the paper's two shapes); cols and rows are",
        "the faer batch with states as columns or as rows; portable is the project's own kernel",
        "(`BatchMlp::forward`, states as rows; the bits of per-sample on every CPU, and what every",
        "result runs). Ratios are against per-sample.",
        f"Peak: {fmt(peak_flops)}FLOP/s f32 estimated as clock × {lanes} lanes × 2 FMA ports × 2 flops,",
        "so a 7-18-7 state (252 multiply-adds, sigmoid not counted) peaks at "
        f"{fmt(peak_flops / (2 * SHAPES['7-18-7']))}states/s.",
        "",
    ]
    for shape, madds in SHAPES.items():
        lines += [
            f"**{shape}**",
            "",
            "| batch | per-sample f64 | cols f32 | rows f32 | portable f32 | cols f64 | rows f64 | portable f64 "
            "| rows f32 / per-sample | portable f32 / per-sample | rows f32 / peak | portable f32 / peak |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for n in (1, 64, 1024, 4096, 65536):
            get = lambda kind: r.get(f"{kind}/{shape}/{n}")
            kinds = ("per_sample_f64", "cols_f32", "rows_f32", "portable_f32", "cols_f64", "rows_f64", "portable_f64")
            cells = [get(k) for k in kinds]
            if not all(cells):
                continue
            base, faer, own = rate(cells[0]), rate(cells[2]), rate(cells[3])
            peak = peak_flops / (2 * madds) if peak_flops else float("nan")
            lines.append(
                f"| {n} | " + " | ".join(fmt(rate(c)) for c in cells)
                + f" | {faer / base:.1f}× | {own / base:.1f}× | {faer / peak:.0%} | {own / peak:.0%} |"
            )
        lines.append("")
    trap = {k.split("/")[-1]: v for k, v in r.items() if k.startswith("sigmoid_after_matmul")}
    if trap:
        lines += [
            "## The exp trap (18 × 4096 f32 activations)",
            "",
            "| pass | time |",
            "|---|---|",
        ]
        for k in sorted(trap):
            lines.append(f"| {k} | {trap[k][0] / 1e3:.1f} µs |")
        lines.append("")
    lines += ["## Simulator and learner", "", "| bench | per second | per element |", "|---|---|---|"]
    for k in sorted(r):
        if k.split("/")[0] in ("env_step", "nnq_7_18_7", "nnq_7_18_7_x8", "fig7_seed", "fig7_lanes", "fig8_seed", "fig8_lanes"):
            ns, n = r[k]
            lines.append(f"| `{k}` | {fmt(rate(r[k]))} | {ns / n:.0f} ns |")
    lines.append("")
    boot = {k.split("/")[-1]: v for k, v in r.items() if k.startswith("bootstrap_")}
    if boot:
        lines += [
            "## The bootstrap (one curve point's interval: 30 seeds, 2000 replicates)",
            "",
            "| route | time | per draw | one by one ÷ this |",
            "|---|---|---|---|",
        ]
        for k in sorted(boot):
            ns, n = boot[k]
            alone = boot.get(k.replace("many_at_once", "one_by_one"))
            ratio = f"{alone[0] / ns:.2f}×" if alone and "many_at_once" in k else ""
            lines.append(f"| `{k}` | {ns / 1e3:.0f} µs | {ns / n:.2f} ns | {ratio} |")
        lines.append("")
    ref = load_reference()
    lines += reference_section(r, ref, name)
    lines += targets(r, peak_flops, ref)
    OUT.parent.mkdir(parents=True, exist_ok=True)
    tmp = OUT.with_suffix(".tmp")
    tmp.write_text("\n".join(lines))
    tmp.replace(OUT)
    print(f"wrote {OUT}")


def wall(args):
    """Seconds of wall time for `qavoid <args> --out <tmp> --cache <tmp>`, or None without
    QAVOID_BIN."""
    binary = os.environ.get("QAVOID_BIN")
    if not binary:
        return None
    with tempfile.TemporaryDirectory() as tmp:
        start = time.monotonic()
        out, cache = os.path.join(tmp, "out"), os.path.join(tmp, "cache")
        subprocess.run([binary, *args, "--out", out, "--cache", cache], check=True, capture_output=True)
        return time.monotonic() - start


def load_reference():
    """The reference run's JSON (benches/reference.py), or None when there is none."""
    if not REFERENCE.exists():
        return None
    return json.loads(REFERENCE.read_text())


def faster_reference(ref, key):
    """(rate, "NumPy"/"JAX") of the faster reference for `key` = "f32/7-18-7/4096", or None."""
    res = ref["results"]
    cands = [(res[f"{lib}_{key}"], label) for lib, label in (("numpy", "NumPy"), ("jax", "JAX")) if f"{lib}_{key}" in res]
    return max(cands) if cands else None


def load_note(ref):
    """The reference run's load average, when it recorded one."""
    load = ref.get("load_average_1min")
    if not load:
        return ""
    return f" The reference ran at a load average of {load['before']}–{load['after']} (1 min)."


def reference_section(r, ref, cpu_name):
    """qavoid's criterion numbers beside the NumPy and JAX reference runs, with the ratios."""
    if ref is None:
        return []
    res = ref["results"]
    m = ref["machine"]
    same = "" if m.get("cpu") == cpu_name else f" **Note: measured on {m.get('cpu')}, not this run's CPU.**"
    lines = [
        "## Against NumPy and JAX (reference runs)",
        "",
        f"Command: `{ref['command']}`. The same computations in Python (what each number is: the",
        "docstring of `benches/reference.py`), pinned to one core with one BLAS and one XLA thread,",
        "medians over repeats.",
        f"Python {ref['python']}, NumPy {ref['numpy']} ({ref.get('blas', '?')}), JAX {ref.get('jax') or '—'}",
        f"(jaxlib {ref.get('jaxlib') or '—'}), {m.get('cpu')}.{same} Ratios are qavoid / reference, qavoid",
        "from this criterion run." + load_note(ref),
        "",
        "Batched forward (states/s): qavoid's `rows` (faer, states as rows) against NumPy (in-place",
        "ufuncs, OpenBLAS) and `jax.jit` (XLA CPU); the ratio is against the faster of the two.",
        "",
    ]
    for shape in SHAPES:
        lines += [
            f"**{shape}**",
            "",
            "| batch | qavoid f32 | NumPy f32 | JAX f32 | ratio f32 | qavoid f64 | NumPy f64 | JAX f64 | ratio f64 |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for n in (1, 64, 1024, 4096, 65536):
            cells = []
            for prec in ("f32", "f64"):
                q = r.get(f"rows_{prec}/{shape}/{n}")
                ref_key = f"{prec}/{shape}/{n}"
                vals = [res.get(f"{lib}_{ref_key}") for lib in ("numpy", "jax")]
                best = faster_reference(ref, ref_key)
                cells += [fmt(rate(q)) if q else "—"] + [fmt(v) if v else "—" for v in vals]
                cells.append(f"{rate(q) / best[0]:.1f}× {best[1]}" if q and best else "—")
            if any(c != "—" for c in cells):
                lines.append(f"| {n} | " + " | ".join(cells) + " |")
        lines.append("")
    numpy_loop = res.get("numpy_loop/fig7_seed_env_steps")
    lanes = {k: v for k, v in res.items() if k.startswith("jax_lanes/")}
    # The reference trains fig7: only fig7's benches stand beside it.
    ours = {k: v for k, v in r.items() if k.split("/")[0] in ("fig7_seed", "fig7_lanes")}
    if ours and (numpy_loop or lanes):
        lines += [
            "Online NN-Q training of fig7, environment included (env-steps/s): qavoid's criterion",
            "benches against a per-step NumPy loop of the same seed (training and evaluations, as",
            "`run_seed` runs them)" + (" and against JAX lanes (`vmap` over seeds, `lax.scan` over" if lanes else "."),
        ]
        if lanes:
            lines.append("steps, f64, training episodes only; steps summed over all lanes).")
        lines += ["", "| qavoid bench | qavoid | reference | reference env-steps/s | ratio |", "|---|---|---|---|---|"]
        refs = ([("NumPy per-step loop, one seed", numpy_loop)] if numpy_loop else []) + [
            ("JAX lanes, %s seeds" % re.search(r"(\d+)_seeds", k).group(1), v) for k, v in sorted(lanes.items())
        ]
        for k in sorted(ours):
            for label, v in refs:
                lines.append(f"| `{k}` | {fmt(rate(ours[k]))} | {label} | {fmt(v)} | {times(rate(ours[k]) / v)} |")
        lines.append("")
    return lines


def targets(r, peak_flops, ref=None):
    """The issue's targets, each with what this run measured."""
    rows = []

    def add(what, target, value, ok):
        rows.append(f"| {what} | {target} | {value} | {'yes' if ok else '**no**'} |")

    p = r.get("per_sample_f64/7-18-7/4096")
    best = faster_reference(ref, "f32/7-18-7/4096") if ref else None
    for kind, label in (("rows", "faer rows"), ("portable", "portable")):
        b = r.get(f"{kind}_f32/7-18-7/4096")
        if not b:
            continue
        what = f"batched 7-18-7 f32 forward, batch 4096 ({label})"
        add(what, "≥ 40 M states/s", f"{fmt(rate(b))}states/s", rate(b) >= 40e6)
        if p:
            add("… against the per-sample loop", "≥ 4×", f"{rate(b) / rate(p):.1f}×", rate(b) / rate(p) >= 4)
        if peak_flops:
            frac = rate(b) / (peak_flops / (2 * SHAPES["7-18-7"]))
            add("… as a fraction of the FMA peak", "≥ 30 %", f"{frac:.0%}", frac >= 0.3)
        if best:
            ratio = rate(b) / best[0]
            add(
                "… against the faster of NumPy and JAX",
                "≥ 5×",
                f"{ratio:.1f}× ({best[1]}: {fmt(best[0])}states/s)",
                ratio >= 5,
            )
    lane_runs = {k: v for k, v in r.items() if "lane" in k.split("/")[0] and "fig7" in k}
    res = ref["results"] if ref else {}
    loop = res.get("numpy_loop/fig7_seed_env_steps")
    peer = max((v for k, v in res.items() if k.startswith("jax_lanes/")), default=None)
    for k, v in sorted(lane_runs.items()):
        add(f"Training, fig7, all lanes (`{k}`)", "≥ 4 M env-steps/s", f"{fmt(rate(v))}steps/s", rate(v) >= 4e6)
        if loop:
            add("… against the NumPy loop", "about 300×", times(rate(v) / loop), rate(v) / loop >= 300)
        if peer:
            add("… against the JAX lanes peer", "about 4×", times(rate(v) / peer), rate(v) / peer >= 4)
    e = r.get("env_step/static_fig7")
    if e:
        add("env step, static (fig7)", "≥ 5 M steps/s", f"{fmt(rate(e))}steps/s", rate(e) >= 5e6)
    t = r.get("fig7_seed/300_epochs_env_steps")
    if t:
        add("online NN-Q training, env included (a fig7 seed)", "≥ 1 M env-steps/s", f"{fmt(rate(t))}steps/s", rate(t) >= 1e6)
    fig7 = wall(["reproduce", "fig7", "--fresh"])
    if fig7 is not None:
        add("`reproduce fig7 --fresh` (30 seeds), wall, all cores", "< 10 s", f"{fig7:.1f} s", fig7 < 10)
        every = wall(["reproduce", "all", "--fresh"])
        add("`reproduce all --fresh`, wall, all cores", "< 30 s", f"{every:.0f} s", every < 30)
    if not rows:
        return []
    return ["## Targets", "", "| target | wanted | measured | met |", "|---|---|---|---|", *rows, ""]


if __name__ == "__main__":
    main()
