#!/usr/bin/env bash
# Training that outlives a device call: one detached process per run, collected by later calls.
#
#   bash tools/device_bg.sh start LABEL STAGE MINUTES [RESUME] [extra hydra overrides...]
#   bash tools/device_bg.sh collect SECONDS LABEL [LABEL ...]
#   bash tools/device_bg.sh stop LABEL [LABEL ...]
#
# Why: tools/device_chunk.sh starts a new process in every call, and each start costs ~40-55 s
# (imports, Warp modules, graph capture) and resets every world at once. The first rollouts after
# such a start all come from the first seconds of an episode, and in S3 runs 7-8 the training
# success fell to 0.02-0.2 after some of those starts and took up to ~80 iterations to come back
# (TRAINING.md, "The chunk starts"). One process for the whole window starts once.
#
# start: launches `python -m badminton_rl.train stage=STAGE` (NUM_ENVS worlds, default 4096) in a
#   new process session (setsid), which the device tool lets run on after the call returns, until
#   MINUTES of wall time (max_minutes) or until the machine goes back. Its folder is
#   /tmp/runs/LABEL (fixed, so that later calls find it; it must not exist yet); a checkpoint every
#   SAVE_INTERVAL iterations (default 20; written atomically, so a listed one is complete).
#   Extra overrides come after the script's own, and Hydra takes the last value: `max_iterations=N`
#   ends the run N iterations after its resume point (for runs compared at the same iteration).
#   AFTER=OTHER (no RESUME): the new run waits for run OTHER to end and resumes from its
#   model_last.pt, so that a stage switch inside one window costs no call (an S2 run ended by
#   max_iterations, then S3 from its end); if OTHER fails, the new run ends with rc 3 untrained.
# collect: waits until SECONDS have passed or every named run has ended, then copies each run's
#   newest checkpoint (model_last.pt once the run has ended, else the highest model_N.pt) as
#   $OUT/LABEL_model_last.pt, its events and its log to $OUT, and prints each run's state. Call it
#   in every device call while the runs train: the machine goes back after ~30 s without a call,
#   and the runs with it. A fresh machine resumes from the returned copies (device_chunk.sh or
#   start, with RESUME). With AVERAGE_FROM=N set, it also writes $OUT/LABEL_mean.pt, the mean of
#   the run's actors in its checkpoints from iteration N on (tools/average_actors.py; one
#   checkpoint alone is no mean, and then none is written): the deterministic policy swings
#   between checkpoints, and a mean along the run smooths it (TRAINING.md, "S3, run 13").
#   AVERAGE_LAST=K (alone or with AVERAGE_FROM) averages only the newest K of those: on a run
#   still climbing, a mean from a fixed iteration lags it (TRAINING.md, "The 2 h line's S3").
#   KEEP_ITER=N also copies each run's model_N.pt, if it has one, as $OUT/LABEL_model_N.pt (a
#   checkpoint for a comparison at equal compute, TRAINING.md "The curriculum ablations").
#   PACK_LOGS=1 packs the copied logs and events into one $OUT/logs.tgz: the device tool brings
#   back at most 8 files, and three runs' checkpoints, events and logs are 9. Without it, a copied
#   log or events file over GZIP_OVER bytes (default 8 MiB) is gzipped in $OUT (FILE.gz): the tool
#   brings back no file over 16 MiB, and one 26-minute run's events passed that in session 52.
# stop: ends the named runs (SIGTERM: no checkpoint is written; collect first).
#
# DEVICE=cpu PYTHON=.venv/bin/python NUM_ENVS=4 OUT=/tmp/o is a local dry run.
set -euo pipefail
cmd=${1:?"start|collect|stop"}; shift
runs=${RUNS_DIR:-/tmp/runs}
py=${PYTHON:-python}; device=${DEVICE:-cuda}
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1

newest_checkpoint() {  # LABEL: the run's newest complete checkpoint, or nothing
  local dir=$runs/$1
  if [[ -f $runs/$1.rc && -f $dir/model_last.pt ]]; then
    echo "$dir/model_last.pt"; return
  fi
  [[ -d $dir ]] || return 0  # a run that failed before Hydra made its folder
  find "$dir" -maxdepth 1 -name 'model_[0-9]*.pt' -printf '%f\n' 2>/dev/null \
    | sed -n 's/^model_\([0-9]*\)\.pt$/\1/p' | sort -n | tail -1 | sed "s|.*|$dir/model_&.pt|"
}

alive() {  # LABEL: is its training process still there?
  pgrep -f "hydra.run.dir=$runs/$1( |\$)" > /dev/null
}

case $cmd in
  start)
    label=${1:?label}; stage=${2:?stage}; minutes=${3:?minutes}; resume=${4:-}
    shift $(( $# >= 4 ? 4 : $# ))
    if [[ $device == cuda* ]]; then
      test -f /tmp/site/.ready \
        || { echo "packages not staged (run each .device part's stage.sh first)"; exit 2; }
    fi
    dir=$runs/$label
    if [[ -e $dir ]]; then echo "$dir exists: another label, or collect/stop that run"; exit 2; fi
    after=${AFTER:-}
    if [[ -n $after ]]; then
      [[ -z $resume ]] || { echo "AFTER=$after resumes from its end: give no RESUME"; exit 2; }
      [[ -e $runs/$after.log ]] || { echo "AFTER=$after: no such run in $runs"; exit 2; }
      for _ in 1 2 3 4 5 6 7 8 9 10; do  # a run started just before may not be up yet
        [[ -f $runs/$after.rc ]] || alive "$after" && break
        sleep 0.5
      done
      if ! [[ -f $runs/$after.rc ]] && ! alive "$after"; then
        echo "AFTER=$after: that run is gone without an exit status (stopped or killed)"; exit 2
      fi
    fi
    if [[ -n $resume ]]; then
      # the run's working directory is not this one's for long (Hydra): an absolute path
      [[ -e $resume ]] || { echo "resume checkpoint not found: $resume"; exit 2; }
      resume=$(realpath "$resume")
    fi
    mkdir -p "$runs"
    args=(stage="$stage" num_envs="${NUM_ENVS:-4096}" device="$device" max_iterations=100000
          max_minutes="$minutes" save_interval="${SAVE_INTERVAL:-20}" hydra.run.dir="$dir")
    [[ -n $resume ]] && args+=(resume="$resume")
    [[ -n $after ]] && args+=(resume="$runs/$after/model_last.pt")
    rm -f "$runs/$label.rc"
    : > "$runs/$label.log"  # at once, so that a run started AFTER this one finds it
    # the exit status goes to LABEL.rc once the run ends; the log to LABEL.log. With AFTER, the
    # process first waits for that run's exit status: rc 0 and its model_last.pt, or it gives up
    # with rc 3 (in LABEL.rc, the reason in LABEL.log) and trains nothing.
    # The rc file is written whole (temp file + rename), so a waiter never reads it half-made; a
    # run gone without one (stop, kill) ends the wait after three missed looks (6 s) with rc 3.
    AFTER_RC=${after:+$runs/$after.rc} setsid nohup bash -c '
      log=$1.log; rc_file=$1.rc; other=${AFTER_RC%.rc}
      finish() { echo "$1" > "$rc_file.tmp"; mv "$rc_file.tmp" "$rc_file"; }
      give_up() { echo "AFTER: $other $*; nothing trained" > "$log"; finish 3; exit; }
      if [[ -n $AFTER_RC ]]; then
        echo "waiting for $other to end" > "$log"
        missed=0
        while [[ ! -s $AFTER_RC ]]; do
          if pgrep -f "hydra.run.dir=$other( |\$)" > /dev/null; then missed=0
          else missed=$((missed + 1)); fi
          (( missed < 3 )) || give_up "is gone without an exit status (stopped or killed)"
          sleep 2
        done
        [[ $(cat "$AFTER_RC") == 0 && -f $other/model_last.pt ]] \
          || give_up "ended with rc $(cat "$AFTER_RC") or without model_last.pt"
      fi
      "$0" -m badminton_rl.train "${@:2}" > "$log" 2>&1
      finish $?' \
      "$py" "$runs/$label" "${args[@]}" "$@" < /dev/null > /dev/null 2>&1 &
    echo "started $label (pid $!): stage=$stage, $minutes min, folder $dir, log $runs/$label.log" \
      "${after:+(waits for $after to end, then resumes from its model_last.pt)}"
    ;;
  collect)
    seconds=${1:?seconds}; shift
    (( $# )) || { echo "name at least one label"; exit 2; }
    dest=${OUT:?"set OUT (where the files go)"}
    mkdir -p "$dest"
    end=$(( $(date +%s) + seconds ))
    while (( $(date +%s) < end )); do
      running=0
      for label in "$@"; do [[ ! -f $runs/$label.rc ]] && alive "$label" && running=1; done
      (( running )) || break
      sleep 5
    done
    for label in "$@"; do
      dir=$runs/$label
      if [[ ! -d $dir && ! -f $runs/$label.log ]]; then echo "$label: no such run"; continue; fi
      if [[ -f $runs/$label.rc ]]; then state="ended, rc $(cat "$runs/$label.rc")"
      elif alive "$label"; then state=running
      else state="gone (stopped or killed; no exit status)"; fi
      ck=$(newest_checkpoint "$label")
      if [[ -n $ck ]]; then cp "$ck" "$dest/${label}_model_last.pt"; fi
      for f in "$dir"/events.out.tfevents.*; do [[ -f $f ]] && cp "$f" "$dest/${label}_$(basename "$f")"; done
      [[ -f $runs/$label.log ]] && cp "$runs/$label.log" "$dest/train_${label}.log"
      if [[ -n ${KEEP_ITER:-} && -f $dir/model_$KEEP_ITER.pt ]]; then
        cp "$dir/model_$KEEP_ITER.pt" "$dest/${label}_model_$KEEP_ITER.pt"
      fi
      if [[ -n ${AVERAGE_FROM:-}${AVERAGE_LAST:-} && -d $dir ]]; then
        "$py" tools/average_actors.py --run-dir "$dir" --from-iter "${AVERAGE_FROM:-0}" \
          ${AVERAGE_LAST:+--last "$AVERAGE_LAST"} --out "$dest/${label}_mean.pt" 2>&1 \
          | tail -1 || true
      fi
      it=$(grep -o "Learning iteration [0-9]*" "$runs/$label.log" 2>/dev/null | tail -1 \
           | awk '{print $3}' || true)  # none yet, or a run that failed before its first
      echo "$label: $state; at iteration ${it:-?}; checkpoint ${ck:-none yet}"
      grep -E "Hit/success_rate|done:|Error|error:|^AFTER:" "$runs/$label.log" 2>/dev/null \
        | tail -2 || true
    done
    if [[ -z ${PACK_LOGS:-} ]]; then  # one file over the tool's 16 MiB would not come back at all
      for label in "$@"; do
        for f in "$dest/train_$label.log" "$dest/${label}"_events.out.tfevents.*; do
          [[ -f $f && ! $f == *.gz ]] || continue
          if (( $(stat -c %s "$f") > ${GZIP_OVER:-8388608} )); then
            gzip -f "$f" && echo "gzipped $(basename "$f") ($(stat -c %s "$f.gz") bytes)"
          fi
        done
      done
    fi
    if [[ -n ${PACK_LOGS:-} ]]; then
      packed=()
      for label in "$@"; do
        for f in "$dest/train_$label.log" "$dest/${label}"_events.out.tfevents.*; do
          [[ -f $f ]] && packed+=("$(basename "$f")")
        done
      done
      if (( ${#packed[@]} )); then
        tar czf "$dest/logs.tgz" -C "$dest" "${packed[@]}" && (cd "$dest" && rm -f "${packed[@]}")
        echo "packed ${#packed[@]} logs and event files into $dest/logs.tgz"
      fi
    fi
    # the device tool's limits on what comes back: say so now, not after the call, when files are
    # simply missing (8 files, 16 MiB each, 64 MiB together)
    nfiles=0; total=0
    for f in "$dest"/*; do
      [[ -f $f ]] || continue
      size=$(stat -c %s "$f"); nfiles=$((nfiles + 1)); total=$((total + size))
      if (( size > 16777216 )); then
        echo "warning: $(basename "$f") is over 16 MiB; the device tool will not bring it back"
      fi
    done
    if (( nfiles > 8 || total > 67108864 )); then
      echo "warning: $nfiles files, $((total / 1048576)) MiB in $dest; the device tool brings" \
        "back at most 8 files, 64 MiB together (PACK_LOGS=1 packs the logs)"
    fi
    ;;
  stop)
    for label in "$@"; do
      if alive "$label"; then pkill -TERM -f "hydra.run.dir=$runs/$label( |\$)"; echo "stopped $label"
      else echo "$label: not running"; fi
    done
    ;;
  *) echo "unknown command $cmd (start, collect, stop)"; exit 2 ;;
esac
