#!/usr/bin/env bash
# Bring up a real one-node Slurm cluster (munged + slurmctld + slurmd) on this
# machine, as root, without systemd or cgroups. Idempotent: running it again
# with the cluster up only re-checks it (and restarts the Slurm daemons if the
# rendered slurm.conf changed).
#
#   bash .ci/slurm/start-cluster.sh          # install if needed, start, wait idle
#   bash .ci/slurm/start-cluster.sh --status # show daemons and sinfo
#   bash .ci/slurm/start-cluster.sh --stop   # stop slurmd, slurmctld, munged
#
# Environment knobs (all optional):
#   SLURM_CI_PARTITION  partition name            (default: debug)
#   SLURM_CI_TIMEOUT    seconds to wait for idle  (default: 60)
#   SLURM_CI_USER       SlurmUser for slurmctld   (default: slurm)
#
# The daemons are started detached (setsid, stdio to files), so they keep
# running after this script exits and never hold the caller's pipes open.
set -euo pipefail
# The daemons live in /usr/sbin, which a minimal PATH may lack.
export PATH="$PATH:/usr/sbin:/sbin"

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
TEMPLATE="$HERE/slurm.conf.in"
CONF_DIR=/etc/slurm
CONF="$CONF_DIR/slurm.conf"
CGROUP_CONF="$CONF_DIR/cgroup.conf"
STATE_DIR=/var/lib/slurm
LOG_DIR=/var/log/slurm
MUNGE_KEY=/etc/munge/munge.key
MUNGE_RUN=/run/munge
MUNGE_LOG=/var/log/munge/munged.log
CTLD_PID=/run/slurmctld.pid
SLURMD_PID=/run/slurmd.pid
PARTITION="${SLURM_CI_PARTITION:-debug}"
TIMEOUT="${SLURM_CI_TIMEOUT:-60}"
SLURM_USER="${SLURM_CI_USER:-slurm}"
HOST="$(hostname -s)"

log() { echo "[slurm-ci] $*"; }

show_logs() {
    local f
    for f in "$LOG_DIR/slurmctld.log" "$LOG_DIR/slurmctld.stdout" \
        "$LOG_DIR/slurmd.log" "$LOG_DIR/slurmd.stdout" "$MUNGE_LOG"; do
        if [[ -s "$f" ]]; then
            echo "----- tail -n 30 $f -----" >&2
            tail -n 30 "$f" >&2 || true
        fi
    done
}

die() {
    echo "[slurm-ci] ERROR: $*" >&2
    show_logs
    exit 1
}

# Any other failing command (set -e) also reports, with the logs.
trap 'die "command failed at line $LINENO: $BASH_COMMAND"' ERR

# alive PID: the process exists and is not a zombie (a killed daemon's
# zombie lingers until PID 1 reaps it, and kill -0 succeeds on it).
alive() {
    local st
    st="$(sed -E 's/^.*\) ([A-Za-z]).*$/\1/' "/proc/$1/stat" 2>/dev/null)" || return 1
    [[ -n "$st" && "$st" != Z && "$st" != X ]]
}

# pid_of NAME PIDFILE: print the pid if PIDFILE names a live process called NAME.
pid_of() {
    local name="$1" pidfile="$2" pid comm
    [[ -r "$pidfile" ]] || return 1
    pid="$(tr -dc '0-9' <"$pidfile")"
    [[ -n "$pid" ]] || return 1
    alive "$pid" || return 1
    comm="$(cat "/proc/$pid/comm" 2>/dev/null)" || return 1
    [[ "$comm" == "$name"* ]] || return 1
    echo "$pid"
}

# stop_daemon NAME PIDFILE: SIGTERM, wait up to 30 s, then SIGKILL.
stop_daemon() {
    local name="$1" pidfile="$2" pid i
    pid="$(pid_of "$name" "$pidfile")" || { log "$name not running"; return 0; }
    log "stopping $name (pid $pid)"
    kill -TERM "$pid" 2>/dev/null || true
    for ((i = 0; i < 60; i++)); do
        if ! alive "$pid"; then
            # (slurmctld leaves its pid file behind; Debian's slurmctld
            # prerm then runs scancel against a dead controller and fails)
            rm -f "$pidfile"
            return 0
        fi
        sleep 0.5
    done
    log "$name did not exit after 30 s, killing it"
    kill -KILL "$pid" 2>/dev/null || true
    sleep 0.5
    rm -f "$pidfile"
}

# wait_pid NAME PIDFILE SECONDS: wait until the daemonized NAME wrote its pid.
wait_pid() {
    local name="$1" pidfile="$2" secs="$3" i
    for ((i = 0; i < 2 * secs; i++)); do
        pid_of "$name" "$pidfile" >/dev/null && return 0
        sleep 0.5
    done
    return 1
}

munge_ok() { munge -n 2>/dev/null | unmunge >/dev/null 2>&1; }

node_state() { sinfo -h -N -n "$HOST" -o '%T' 2>/dev/null | head -n 1; }

status() {
    local n
    for n in munged:"$MUNGE_RUN/munged.pid" slurmctld:"$CTLD_PID" slurmd:"$SLURMD_PID"; do
        if p="$(pid_of "${n%%:*}" "${n#*:}")"; then
            log "${n%%:*}: running (pid $p)"
        else
            log "${n%%:*}: not running"
        fi
    done
    sinfo 2>&1 || true
}

case "${1:-}" in
--stop)
    stop_daemon slurmd "$SLURMD_PID"
    stop_daemon slurmctld "$CTLD_PID"
    stop_daemon munged "$MUNGE_RUN/munged.pid"
    exit 0
    ;;
--status)
    status
    exit 0
    ;;
"") ;;
*)
    echo "usage: $0 [--stop|--status]" >&2
    exit 2
    ;;
esac

[[ "$(id -u)" == 0 ]] || die "must run as root"
[[ -r "$TEMPLATE" ]] || die "missing template $TEMPLATE"

# ---------------------------------------------------------------- packages
need_install=0
for b in munged munge unmunge slurmctld slurmd sbatch scontrol sinfo squeue; do
    command -v "$b" >/dev/null 2>&1 || need_install=1
done
if ((need_install)); then
    log "installing slurm-wlm and munge (apt-get, no recommends)"
    t0=$SECONDS
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq >/tmp/slurm-ci-apt.log 2>&1 || {
        cat /tmp/slurm-ci-apt.log >&2
        die "apt-get update failed"
    }
    # --no-install-recommends: 9 packages instead of ~43 (the recommends are
    # optional plugins: hdf5, influxdb, ipmi, rrd, rsmi, jwt, ...).
    apt-get install -y -qq --no-install-recommends -o Dpkg::Use-Pty=0 \
        slurm-wlm munge >>/tmp/slurm-ci-apt.log 2>&1 || {
        tail -n 40 /tmp/slurm-ci-apt.log >&2
        die "apt-get install slurm-wlm munge failed"
    }
    log "installed in $((SECONDS - t0)) s"
fi
log "$(slurmctld -V 2>&1), $(munged -V 2>&1 | head -n 1)"
id munge >/dev/null 2>&1 || die "user munge missing (munge package not installed?)"
id "$SLURM_USER" >/dev/null 2>&1 || die "user $SLURM_USER missing"

# ---------------------------------------------------------------- munge
install -d -o munge -g munge -m 0700 /etc/munge /var/log/munge
install -d -o munge -g munge -m 0711 /var/lib/munge
install -d -o munge -g munge -m 0755 "$MUNGE_RUN"
key_created=0
if [[ ! -s "$MUNGE_KEY" ]]; then
    key_created=1
    log "creating munge key $MUNGE_KEY"
    rm -f "$MUNGE_KEY"
    if command -v mungekey >/dev/null 2>&1; then
        mungekey --create --keyfile="$MUNGE_KEY" --force
    else
        dd if=/dev/urandom of="$MUNGE_KEY" bs=1024 count=1 status=none
    fi
fi
chown munge:munge "$MUNGE_KEY"
chmod 0400 "$MUNGE_KEY"
# A munged (and Slurm daemons) still running with an older key must restart.
if ((key_created)); then
    stop_daemon slurmd "$SLURMD_PID"
    stop_daemon slurmctld "$CTLD_PID"
    stop_daemon munged "$MUNGE_RUN/munged.pid"
fi

if munge_ok; then
    log "munged already running"
else
    # A stale socket/pid from a killed munged makes the new one refuse to start.
    if ! pid_of munged "$MUNGE_RUN/munged.pid" >/dev/null; then
        rm -f "$MUNGE_RUN/munged.pid" "$MUNGE_RUN"/munge.socket.2*
    fi
    log "starting munged"
    # munged forks into the background itself; it must run as user munge.
    setsid runuser -u munge -- /usr/sbin/munged </dev/null >>/var/log/munge/munged.stdout 2>&1 ||
        die "munged failed to start (see $MUNGE_LOG)"
    for ((i = 0; i < 20; i++)); do
        munge_ok && break
        sleep 0.5
    done
    munge_ok || die "munge credential round trip (munge -n | unmunge) fails"
fi
log "munge OK"

# ---------------------------------------------------------------- slurm.conf
# Hardware as slurmd itself detects it; a NodeName line claiming more CPUs or
# memory than slurmd finds makes slurmctld drain the node ("Low RealMemory").
hw="$(slurmd -C 2>/dev/null | head -n 1 || true)"
if [[ "$hw" == NodeName=* ]]; then
    node_hw="$(tr ' ' '\n' <<<"$hw" | grep -E '^(CPUs|Boards|SocketsPerBoard|CoresPerSocket|ThreadsPerCore|RealMemory)=' | tr '\n' ' ')"
else
    node_hw="CPUs=$(nproc) RealMemory=$(free -m | awk '/^Mem:/ {print $2}')"
fi
node_hw="${node_hw% }"

rendered="$(mktemp)"
trap 'rm -f "$rendered"' EXIT
sed -e "s|@HOST@|$HOST|g" \
    -e "s|@SLURM_USER@|$SLURM_USER|g" \
    -e "s|@STATE_DIR@|$STATE_DIR|g" \
    -e "s|@LOG_DIR@|$LOG_DIR|g" \
    -e "s|@PARTITION@|$PARTITION|g" \
    -e "s|@NODE_HW@|$node_hw|g" \
    "$TEMPLATE" >"$rendered"
if grep -v '^#' "$rendered" | grep -q '@[A-Z_]*@'; then
    die "unfilled placeholder in rendered slurm.conf: $(grep -v '^#' "$rendered" | grep '@[A-Z_]*@')"
fi

install -d -m 0755 "$CONF_DIR"
conf_changed=0
if ! cmp -s "$rendered" "$CONF"; then
    conf_changed=1
    install -m 0644 "$rendered" "$CONF"
    log "wrote $CONF ($node_hw)"
fi
# No cgroup.conf: with proctrack/linuxproc and task/none nothing uses cgroups.
# slurmd 22.05 still initialises its cgroup plugin at start (default
# CgroupPlugin=autodetect, which works here), and 22.05 has no
# CgroupPlugin=disabled (slurmd dies with "cannot find cgroup plugin for
# disabled"), so an old file carrying that setting is removed.
if [[ -f "$CGROUP_CONF" ]] && grep -q '^CgroupPlugin=disabled' "$CGROUP_CONF"; then
    rm -f "$CGROUP_CONF"
    conf_changed=1
    log "removed $CGROUP_CONF (CgroupPlugin=disabled is not valid in 22.05)"
fi

install -d -o "$SLURM_USER" -g "$SLURM_USER" -m 0755 "$STATE_DIR" "$STATE_DIR/slurmctld" "$LOG_DIR"
install -d -o root -g root -m 0755 "$STATE_DIR/slurmd"

# ---------------------------------------------------------------- daemons
if ((conf_changed)); then
    if pid_of slurmd "$SLURMD_PID" >/dev/null || pid_of slurmctld "$CTLD_PID" >/dev/null; then
        log "configuration changed: restarting the Slurm daemons"
        stop_daemon slurmd "$SLURMD_PID"
        stop_daemon slurmctld "$CTLD_PID"
    fi
fi

# start_daemon NAME PIDFILE: starts /usr/sbin/NAME detached unless it runs.
# Without -D each daemon detaches itself; both are started as root (slurmctld
# drops to SlurmUser after reading the config; slurmd must stay root, it
# starts job steps as the submitting user).
start_daemon() {
    local name="$1" pidfile="$2"
    if pid_of "$name" "$pidfile" >/dev/null; then
        log "$name already running (pid $(pid_of "$name" "$pidfile"))"
        return
    fi
    log "starting $name"
    rm -f "$pidfile"
    setsid "/usr/sbin/$name" </dev/null >>"$LOG_DIR/$name.stdout" 2>&1 || die "$name failed to start"
    wait_pid "$name" "$pidfile" 15 || die "$name did not stay up"
}

start_daemon slurmctld "$CTLD_PID"
for ((i = 0; i < 2 * TIMEOUT; i++)); do
    scontrol ping 2>/dev/null | grep -q 'is UP' && break
    sleep 0.5
done
scontrol ping 2>/dev/null | grep -q 'is UP' || die "slurmctld does not answer 'scontrol ping' after ${TIMEOUT} s"
log "slurmctld UP"

start_daemon slurmd "$SLURMD_PID"

# ---------------------------------------------------------------- node idle
deadline=$((SECONDS + TIMEOUT))
last_resume=-100
state=""
while ((SECONDS < deadline)); do
    pid_of slurmd "$SLURMD_PID" >/dev/null || die "slurmd exited"
    pid_of slurmctld "$CTLD_PID" >/dev/null || die "slurmctld exited"
    state="$(node_state)"
    case "$state" in
    idle | mixed | allocated | completing)
        break
        ;;
    down* | drain* | fail*)
        # A node left down by an earlier run (or drained for a transient
        # reason) is resumed once its slurmd is registered.
        if ((SECONDS - last_resume >= 5)); then
            log "node $HOST is '$state' ($(sinfo -h -N -n "$HOST" -o '%E' 2>/dev/null)); resuming"
            scontrol update NodeName="$HOST" State=RESUME 2>&1 || true
            last_resume=$SECONDS
        fi
        ;;
    esac
    sleep 1
done
case "$state" in
idle | mixed | allocated | completing) ;;
*)
    sinfo -N -l >&2 || true
    scontrol show node "$HOST" >&2 || true
    die "node $HOST not idle after ${TIMEOUT} s (state '$state')"
    ;;
esac
log "cluster up: node $HOST is $state"
sinfo
