#!/usr/bin/env bash
# Recompute, with a built qavoid binary, every committed result and the γ tuning runs, for the
# tests that compare them with what is committed (tests/reproduction.rs, tests/tuning.rs):
#
#   bash .ci/fresh-results.sh QAVOID_BIN DIR
#   QAVOID_FRESH_RESULTS=DIR cargo test --test reproduction --test tuning
#
# DIR/results/<id>  `reproduce all --fresh`: every experiment, ablation and the baselines
# DIR/tuning/<name> `run experiments/tuning/<name>.toml --fresh`
#
# The release binary computes these in minutes where the test profile, in process, took about
# half an hour of CI's time. The test profile's own runs are compared too, of the main
# experiments against the committed results (tests/reproduction.rs), and of every experiment at
# its reduced size run to run (tests/determinism.rs); the ablations, the baselines and the tuning
# runs at full size only here. Each run uses a cache of its own in DIR, so nothing is reused from an
# earlier run.
set -euo pipefail
if [ "$#" -ne 2 ]; then
    echo "usage: $0 QAVOID_BIN DIR" >&2
    exit 2
fi
bin=$1
dir=$2
cd "$(dirname "$0")/.."
mkdir -p "$dir"
"$bin" reproduce all --fresh --out "$dir/results" --cache "$dir/cache" >"$dir/reproduce-all.log"
for file in experiments/tuning/*.toml; do
    name=$(basename "$file" .toml)
    "$bin" run "$file" --fresh --out "$dir/tuning/$name" --cache "$dir/cache" >>"$dir/tuning.log"
done
echo "fresh results in $dir ($(ls "$dir/results" | wc -l) studies, $(ls "$dir/tuning" | wc -l) tuning runs)"
