#!/usr/bin/env bash
# Commit each finished run of a study as it completes: its config.json, evaluations.csv,
# final.json and timing.csv (checkpoints and weights are git-ignored), plus the sweep's sweep.json and
# selection.json. Only these paths enter each commit, whatever else is staged.
#
#   studies/tools/commit_finished_runs.sh results/reproduction [seconds between passes, default 300]
#
# A re-run of the study skips every committed run, so an interrupted study loses at most the
# runs in flight.
set -u
dir=${1:?usage: $0 STUDY_DIR [INTERVAL_SECONDS]}
every=${2:-300}
cd "$(git rev-parse --show-toplevel)" || exit 1
while true; do
  mapfile -t new < <(find "$dir" -name final.json 2>/dev/null | xargs -r -n1 dirname | sort -u | while read -r run; do
        git ls-files --error-unmatch "$run/final.json" >/dev/null 2>&1 || echo "$run"; done)
  if [ ${#new[@]} -gt 0 ]; then
    paths=()
    for run in "${new[@]}"; do
      paths+=("$run/config.json" "$run/evaluations.csv" "$run/final.json")
      [ -f "$run/timing.csv" ] && paths+=("$run/timing.csv")  # the run's seconds (runs before 2026-12-18 kept them in final.json)
    done
    paths+=($(find "$dir" -maxdepth 2 \( -name sweep.json -o -name selection.json \)))
    ok=
    for try in 1 2 3 4 5; do  # another git command may hold the index for a moment
      if git add -- "${paths[@]}" && git commit -q -m "results: ${#new[@]} finished run(s) of $dir" -- "${paths[@]}"; then
        ok=1; break
      fi
      sleep 5
    done
    if [ -n "$ok" ]; then echo "$(date -u +%FT%TZ) committed ${#new[@]} run(s)"
    else echo "$(date -u +%FT%TZ) FAILED to commit ${#new[@]} run(s)"; fi
  fi
  sleep "$every"
done
