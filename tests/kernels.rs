//! Every kernel level this CPU runs (baseline, AVX2, AVX-512, forced with QAVOID_KERNEL: the batch
//! kernels and the sonar's beam lanes) gives the same bytes: reduced runs of fig7, fig8 and combined (the per-sample path and the
//! Q maps), crossing (held-out episodes in lockstep, counterfactuals) and ablation_learner (the
//! replay minibatch's batched targets), every file compared.

mod common;

use std::process::Command;

use qavoid::lane::Kernel;

fn run(id: &str, kernel: Kernel, out: &std::path::Path) {
    let name = match kernel {
        Kernel::Baseline => "baseline",
        Kernel::Avx2 => "avx2",
        Kernel::Avx512 => "avx512",
    };
    let o = Command::new(env!("CARGO_BIN_EXE_qavoid"))
        .args(["reproduce", id, "--quick", "--seeds", "2", "--fresh", "--out"])
        .arg(out)
        .arg("--cache")
        .arg(out.with_extension("cache"))
        .env("QAVOID_KERNEL", name)
        .current_dir(common::root())
        .output()
        .unwrap();
    assert!(o.status.success(), "{id} at {name}: {}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn every_kernel_level_gives_the_same_bytes() {
    let levels = Kernel::available();
    eprintln!("kernel levels on this CPU: {levels:?}");
    let dir = common::scratch("kernels");
    for id in ["fig7", "fig8", "combined", "crossing", "ablation_learner"] {
        let reference = dir.join(format!("{id}-0"));
        run(id, levels[0], &reference);
        for (k, &level) in levels.iter().enumerate().skip(1) {
            let out = dir.join(format!("{id}-{k}"));
            run(id, level, &out);
            common::assert_same_files(&reference, &out);
        }
    }
}

#[test]
fn an_unknown_or_unsupported_kernel_is_one_clear_error() {
    let o = Command::new(env!("CARGO_BIN_EXE_qavoid"))
        .args(["list"])
        .env("QAVOID_KERNEL", "sse9")
        .current_dir(common::root())
        .output()
        .unwrap();
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(e.lines().count(), 1, "{e}");
    assert!(e.contains("QAVOID_KERNEL") && e.contains("sse9"), "{e}");
}
