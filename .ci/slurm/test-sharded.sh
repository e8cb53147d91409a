#!/usr/bin/env bash
# Sharded-vs-unsharded check on a live Slurm cluster (see start-cluster.sh).
#
#   bash .ci/slurm/test-sharded.sh QAVOID_BIN EXPERIMENTS_DIR WORKDIR
#
# 1. QAVOID_BIN reproduce fig7 --quick --seeds 4 --out WORKDIR/reference
# 2. QAVOID_BIN slurm fig7 --shards 4 ... --out WORKDIR/sharded --submit
#    (a job array of 4 shards + a merge job with afterok on the array)
# 3. waits for the merge job (scontrol show job: accounting is off, so there
#    is no sacct), failing fast if any array task or the merge job fails
# 4. diff -r of the two output folders: every file, byte for byte (the
#    manifests, the reports and the Rerun recordings included).
# Exit 0 only if the outputs are identical.
#
# Environment knobs (optional):
#   SHARDED_EXPERIMENT  experiment id                       (default: fig7)
#   SHARDED_SEEDS       seeds                               (default: 4)
#   SHARDED_SHARDS      shards = array tasks                (default: 4)
#   SHARDED_TIMEOUT     seconds to wait for the merge job   (default: 900)
#   SHARDED_SLURM_ARGS  extra args for `qavoid slurm`
#                       (default: --partition <default partition> --cpus-per-task 1)
#
# Sourcing this file (instead of running it) only defines the functions
# (wait_job, submitted_id, ...), so other scripts can reuse them.

log() { echo "[test-sharded] $*"; }
err() { echo "[test-sharded] ERROR: $*" >&2; }

# submitted_id KIND TEXT: the job id from a line "submitted KIND job <ID>".
submitted_id() {
    local kind="$1" text="$2" id
    id="$(grep -oE "submitted $kind job [0-9]+" <<<"$text" | tail -n 1 | awk '{print $4}')"
    [[ -n "$id" ]] || return 1
    echo "$id"
}

# job_records ID: one line per job record of ID (an array job gives one line
# per task, plus one for the still-pending remainder), from scontrol -o.
job_records() { scontrol -o show job "$1" 2>/dev/null || true; }

# field NAME LINE: the value of NAME=... in a `scontrol -o show job` line.
field() { { grep -oE "(^| )$1=[^ ]*" <<<"$2" || true; } | head -n 1 | sed -E "s/^ ?$1=//"; }

# show_job_outputs ID...: one line per job record (array task) with its
# state, reason and exit code, then the tail of the stdout/stderr file of
# every record that did not complete.
show_job_outputs() {
    local id line f seen=" " state what
    for id in "$@"; do
        [[ "$seen" == *" $id "* ]] && continue
        seen+="$id "
        while IFS= read -r line; do
            [[ -n "$line" ]] || continue
            state="$(field JobState "$line")"
            what="$(field JobName "$line")"
            [[ -z "$(field ArrayJobId "$line")" ]] ||
                what="array $(field ArrayJobId "$line") task $(field ArrayTaskId "$line"), $what"
            echo "[test-sharded] job $(field JobId "$line") ($what): $state Reason=$(field Reason "$line") ExitCode=$(field ExitCode "$line") StdOut=$(field StdOut "$line")" >&2
            [[ "$state" == COMPLETED ]] && continue
            for f in $(printf '%s\n' "$(field StdOut "$line")" "$(field StdErr "$line")" | sort -u); do
                if [[ -f "$f" ]]; then
                    echo "----- tail -n 60 $f -----" >&2
                    tail -n 60 "$f" >&2 || true
                    echo "-----" >&2
                fi
            done
        done < <(job_records "$id")
    done
}

# job_summary ID: "STATE:count ..." over the job's records, e.g. for an array
# "COMPLETED:2 RUNNING:2".
job_summary() {
    job_records "$1" | { grep -oE 'JobState=[A-Z_]+' || true; } | sed 's/JobState=//' | sort | uniq -c |
        awk '{printf "%s%s:%s", (NR > 1 ? " " : ""), $2, $1}'
}

# wait_job ID TIMEOUT [WATCH_ID...]
# Waits until every record of job ID is COMPLETED (polling `scontrol show
# job` every 3 s: with accounting off there is no sacct). Returns 0 then.
# Returns 1 as soon as a record of ID or of any WATCH_ID (e.g. the array a
# merge job depends on) ends in a failed state, or ID's dependency can never
# be satisfied; 2 on timeout. On 1 or 2 it prints every record's state and
# the output file tails of the records that did not complete, and cancels
# ID and the WATCH_IDs so nothing is left queued.
wait_job() {
    local id="$1" timeout="$2"
    shift 2
    local watch=("$@") deadline=$((SECONDS + timeout)) last="" now j recs states reason
    while :; do
        for j in "$id" "${watch[@]}"; do
            recs="$(job_records "$j")"
            if [[ -z "$recs" ]]; then
                err "job $j unknown to slurmctld (scontrol show job $j fails)"
                scontrol show job "$j" >&2 || true
                return 1
            fi
            states="$({ grep -oE 'JobState=[A-Z_]+' <<<"$recs" || true; } | sed 's/JobState=//' | sort -u | tr '\n' ' ')"
            if grep -qE 'FAILED|CANCELLED|TIMEOUT|NODE_FAIL|OUT_OF_MEMORY|BOOT_FAIL|DEADLINE|PREEMPTED|REVOKED' <<<"$states"; then
                err "job $j ended badly: $(job_summary "$j")"
                show_job_outputs "$id" "${watch[@]}"
                scancel "$id" "${watch[@]}" 2>/dev/null || true
                return 1
            fi
        done
        recs="$(job_records "$id")"
        reason="$(field Reason "$recs")"
        if [[ "$reason" == DependencyNeverSatisfied* ]]; then
            err "job $id can never start: Reason=$reason"
            show_job_outputs "$id" "${watch[@]}"
            scancel "$id" "${watch[@]}" 2>/dev/null || true
            return 1
        fi
        now="job $id: $(job_summary "$id")"
        for j in "${watch[@]}"; do now+="; job $j: $(job_summary "$j")"; done
        if [[ "$now" != "$last" ]]; then
            log "$now (${SECONDS}s)"
            last="$now"
        fi
        if ! grep -oE 'JobState=[A-Z_]+' <<<"$recs" | grep -qv 'JobState=COMPLETED$'; then
            return 0
        fi
        if ((SECONDS >= deadline)); then
            err "timeout: job $id not COMPLETED after ${timeout} s ($now)"
            show_job_outputs "$id" "${watch[@]}"
            scancel "$id" "${watch[@]}" 2>/dev/null || true
            return 2
        fi
        sleep 3
    done
}

# all_completed ID: every record of ID (every task of an array) COMPLETED.
all_completed() {
    local recs
    recs="$(job_records "$1")"
    [[ -n "$recs" ]] || return 1
    ! grep -oE 'JobState=[A-Z_]+' <<<"$recs" | grep -qv 'JobState=COMPLETED$'
}

# array_timeline ID: each task's start and end (from scontrol), then the
# largest number of tasks that ran at the same time, as "max_concurrent=N".
array_timeline() {
    local line
    while IFS= read -r line; do
        [[ -n "$line" ]] || continue
        echo "task=$(field ArrayTaskId "$line") start=$(field StartTime "$line") end=$(field EndTime "$line") state=$(field JobState "$line")"
    done < <(job_records "$1") | sort -t= -k2 -n
    job_records "$1" | while IFS= read -r line; do
        [[ -n "$line" ]] || continue
        echo "$(field StartTime "$line") 1"
        echo "$(field EndTime "$line") -1"
    done | sort -k1,1 -k2,2n | awk '{ c += $2; if (c > m) m = c } END { print "max_concurrent=" m + 0 }'
}

# compare_outputs REF OTHER: 0 if the two output folders hold the same files
# with the same bytes. Nothing is set aside: qavoid records the canonical
# command (`qavoid reproduce <id> --quick --seeds N`) however the outputs were
# made, and derives every id of a Rerun recording instead of drawing it.
compare_outputs() {
    local ref="$1" other="$2"
    if [[ -z "$(find "$ref" -type f -print -quit)" ]]; then
        err "$ref holds no output files"
        return 1
    fi
    log "diff -r $ref $other ($(find "$ref" -type f | wc -l) files)"
    if ! diff -r "$ref" "$other"; then
        err "output folders differ (above)"
        return 1
    fi
}

main() {
    set -euo pipefail
    if (($# != 3)); then
        echo "usage: $0 QAVOID_BIN EXPERIMENTS_DIR WORKDIR" >&2
        exit 2
    fi
    local bin exps work
    if [[ "$1" == */* ]]; then bin="$(readlink -f "$1")"; else bin="$(command -v "$1" || true)"; fi
    exps="$(readlink -f "$2")"
    mkdir -p "$3"
    work="$(readlink -f "$3")"
    local exp="${SHARDED_EXPERIMENT:-fig7}" seeds="${SHARDED_SEEDS:-4}"
    local shards="${SHARDED_SHARDS:-4}" timeout="${SHARDED_TIMEOUT:-900}"
    [[ -n "$bin" && -x "$bin" ]] || { err "$1 is not an executable"; exit 1; }
    [[ -d "$exps" ]] || { err "$exps is not a folder"; exit 1; }
    command -v sbatch >/dev/null || { err "no sbatch: run .ci/slurm/start-cluster.sh first"; exit 1; }
    scontrol ping | grep -q 'is UP' || { err "slurmctld is not up: run .ci/slurm/start-cluster.sh"; exit 1; }

    local partition
    partition="$(sinfo -h -o '%P' | sed -n 's/\*$//p' | head -n 1)"
    local -a slurm_args
    # shellcheck disable=SC2206 # word splitting of the knob is intended
    slurm_args=(${SHARDED_SLURM_ARGS:---partition ${partition:-debug} --cpus-per-task 1})

    rm -rf "$work/reference" "$work/sharded"

    log "reference: $bin reproduce $exp --quick --seeds $seeds"
    local t0=$SECONDS
    # Both routes run from WORKDIR (and so do the jobs: sbatch's default
    # working directory is the submitting one): manifest.json records
    # `git rev-parse` of the working directory, which must match.
    (cd "$work" && "$bin" reproduce "$exp" --experiments "$exps" --quick --seeds "$seeds" --out "$work/reference")
    log "reference done in $((SECONDS - t0)) s"

    log "sharded: $bin slurm $exp --shards $shards ${slurm_args[*]} --submit"
    local out
    t0=$SECONDS
    if ! out="$(cd "$work" && "$bin" slurm "$exp" --shards "$shards" --experiments "$exps" --quick \
        --seeds "$seeds" --out "$work/sharded" --bin "$bin" "${slurm_args[@]}" --submit 2>&1)"; then
        echo "$out" >&2
        err "qavoid slurm failed"
        exit 1
    fi
    echo "$out"
    local array_id merge_id
    array_id="$(submitted_id array "$out")" || { err "no 'submitted array job <ID>' line in the output"; exit 1; }
    merge_id="$(submitted_id merge "$out")" || { err "no 'submitted merge job <ID>' line in the output"; exit 1; }
    log "array job $array_id, merge job $merge_id"
    # The merge job must really wait for the array.
    local dep
    dep="$(field Dependency "$(job_records "$merge_id" | head -n 1)")"
    log "merge job dependency: ${dep:-<none or already satisfied>}"
    if [[ -n "$dep" && "$dep" != "(null)" && "$dep" != *"afterok:$array_id"* ]]; then
        err "merge job $merge_id does not depend on afterok:$array_id (Dependency=$dep)"
        scancel "$merge_id" "$array_id" 2>/dev/null || true
        exit 1
    fi

    local rc=0
    wait_job "$merge_id" "$timeout" "$array_id" || rc=$?
    if ((rc != 0)); then
        err "sharded run did not complete (wait_job returned $rc)"
        exit 1
    fi
    if ! all_completed "$array_id"; then
        err "merge job completed but not every array task did: $(job_summary "$array_id")"
        show_job_outputs "$array_id"
        exit 1
    fi
    log "sharded run done in $((SECONDS - t0)) s; array: $(job_summary "$array_id")"
    local tasks
    tasks="$(job_records "$array_id" | grep -c 'ArrayTaskId=' || true)"
    if [[ "$tasks" != "$shards" ]]; then
        err "array job $array_id has $tasks tasks, expected $shards"
        exit 1
    fi
    array_timeline "$array_id" | sed 's/^/[test-sharded]   /'
    # afterok: the merge started only once every shard had ended (ISO times
    # from scontrol compare as strings).
    local merge_start last_end
    merge_start="$(field StartTime "$(job_records "$merge_id")")"
    last_end="$(job_records "$array_id" | while IFS= read -r l; do field EndTime "$l"; done | sort | tail -n 1)"
    log "merge started $merge_start, last shard ended $last_end"
    if [[ "$merge_start" < "$last_end" ]]; then
        err "merge job started before the last shard ended"
        exit 1
    fi

    if compare_outputs "$work/reference" "$work/sharded"; then
        log "PASS: sharded output identical to the unsharded reference"
    else
        err "FAIL: sharded output differs from the unsharded reference"
        exit 1
    fi
}

if [[ "${BASH_SOURCE[0]}" == "$0" ]]; then
    main "$@"
fi
