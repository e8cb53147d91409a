//! Golden values: the first draws of every random stream and fingerprints of a reduced fig7
//! run. Any change to the numerics (a stream's derivation, an update rule, the order of draws,
//! a float formatting) changes one of them, so it is seen in review rather than slipping into
//! the results. When a change is intended, update the pinned values in the same commit and say
//! why in its message.

mod common;

use rand::Rng;

use qavoid::experiment::run::run;
use qavoid::experiment::spec::Overrides;
use qavoid::experiment::summary::summarize;
use qavoid::output::tables;
use qavoid::seed::{stream, Purpose};
use qavoid::work::fnv1a64;

const PURPOSES: [(Purpose, &str); 8] = [
    (Purpose::Env, "env"),
    (Purpose::Agent, "agent"),
    (Purpose::Eval, "eval"),
    (Purpose::Bootstrap, "bootstrap"),
    (Purpose::Layout, "layout"),
    (Purpose::Behaviour, "behaviour"),
    (Purpose::Baseline, "baseline"),
    (Purpose::Crossing, "crossing"),
];

/// The first three u64 of stream (master 7, index 0) and of (master 7, index 1), per purpose.
const FIRST_DRAWS: [[u64; 6]; 8] = [
    [
        0x3dcfadcc606a38ef,
        0xffbe33fefbe255f1,
        0x449b5d28b641937e,
        0xeb2d5e9da4c6212a,
        0x368a9c91690b1338,
        0x16388efdea1da4bf,
    ],
    [
        0x69e565ca1fab9031,
        0xfedd3e5fc5d2cbe3,
        0xfc695decf76fc86e,
        0x9e909650a62e05e4,
        0x182a437edccc8b60,
        0x623caa4f868a1427,
    ],
    [
        0xe2a3f206c4b9967f,
        0xefa1828c12fa91e0,
        0x0180d5dcb755121b,
        0xc0a3b4ba0bb2bd50,
        0xf3ea19c24c366a3e,
        0x326ffc54c4ad9f50,
    ],
    [
        0x4f86e0ddc36c9ad2,
        0x4b8fd14800835a9d,
        0x6cd04182dbd59c18,
        0x72f7f5b32e3921d1,
        0x137de9c2b027d453,
        0xfcf377be6a963a61,
    ],
    [
        0x53d87ae098d95a10,
        0x1ff9ffca6281d55b,
        0x099e2c11a97050fc,
        0xedd6425c394bcf58,
        0xdd4b1d2c50893048,
        0x8b4f71df42f9434f,
    ],
    [
        0xdfc0a6fe7bb137c8,
        0x3607a15c5ebf4886,
        0x0437050e32483781,
        0xdf5e1e03f809fe9d,
        0x91950a786ffb8fbb,
        0xa8f1c8b1b20cb577,
    ],
    [
        0xef297c99b26c267a,
        0x9a846ea9e53d596d,
        0x631b46c9eb930484,
        0xfca7604b43cebf68,
        0xb4c3f73f6b10eac5,
        0xfcd746a83936544b,
    ],
    [
        0xf1049fa88a727989,
        0xd50aaa122b0a6545,
        0x57d3b0d1094cc5cf,
        0x09ff0a79011e7746,
        0xce1280bafc3ab9f2,
        0xd55b2b7ca3e40da0,
    ],
];

#[test]
fn the_first_draws_of_every_stream_are_pinned() {
    let mut got = Vec::new();
    for (p, _) in PURPOSES {
        let mut a = stream(7, 0, p);
        let mut b = stream(7, 1, p);
        let mut row = [0u64; 6];
        for (k, v) in row.iter_mut().enumerate() {
            *v = if k < 3 { a.random() } else { b.random() };
        }
        got.push(row);
    }
    let shown: Vec<String> = got
        .iter()
        .map(|r| format!("    [{}],", r.iter().map(|v| format!("{v:#018x}")).collect::<Vec<_>>().join(", ")))
        .collect();
    for ((_, name), (want, have)) in PURPOSES.iter().zip(FIRST_DRAWS.iter().zip(&got)) {
        assert_eq!(want, have, "stream {name} changed; all rows now:\n{}", shown.join("\n"));
    }
}

/// FNV-1a 64 of the reduced fig7 run's summary.json, episodes.csv and eval.csv.
const FIG7_QUICK: [(&str, u64); 3] = [
    ("summary.json", 0xb9ccfc0c3d9c8112),
    ("episodes.csv", 0x65b56237036917b8),
    ("eval.csv", 0xbfe287a7edf2e8e5),
];

#[test]
fn a_reduced_fig7_run_is_pinned() {
    let plan = common::fig7(&Overrides { quick: true, seeds: Some(3) });
    let log = run(&plan, &|| ());
    let summary = summarize(&plan, &log);
    let mut json = serde_json::to_vec_pretty(&summary).unwrap();
    json.push(b'\n');
    let got = [
        ("summary.json", fnv1a64(&json)),
        ("episodes.csv", fnv1a64(&tables::episodes_csv(&log).unwrap())),
        ("eval.csv", fnv1a64(&tables::eval_csv(&log).unwrap())),
    ];
    let shown: Vec<String> = got.iter().map(|(n, h)| format!("(\"{n}\", {h:#018x})")).collect();
    assert_eq!(FIG7_QUICK, got, "the reduced fig7 run changed; now: [{}]", shown.join(", "));
}
