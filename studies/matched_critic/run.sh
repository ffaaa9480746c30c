#!/usr/bin/env bash
# Run (or resume) the matched-critic study on this machine, in the background, as
# docs/studies/matched-critic.md says: the lock's virtual environment, a worktree of the study's commit,
# the tuning, then the paper-scale correction's 30 final runs, then this study's 200 final runs,
# and a committer per results directory. A re-run skips every committed run; runs in flight with a
# checkpoint on this machine resume from it.
#
#   studies/matched_critic/run.sh [WORKDIR, default: the checkout's parent]
set -euo pipefail
repo=$(git rev-parse --show-toplevel)
work=${1:-$(dirname "$repo")}
commit=664ff324
venv=$work/venv-matched-critic
tree=$work/tops-matched-critic
. "$repo/studies/tools/study_env.sh"
study_env "$venv" "$tree" "$commit" "$repo/results/matched-critic/lock.txt"
tune=$work/matched-critic-tuning.yaml  # the sweep without its select block: the same 420 runs
"$venv/bin/python" - "$tree/studies/matched_critic/sweep.yaml" "$tune" <<'PY'
import sys, yaml
spec = yaml.safe_load(open(sys.argv[1])); spec.pop("select")
yaml.safe_dump(spec, open(sys.argv[2], "w"), sort_keys=False)
PY
cat > "$work/matched-critic-chain.sh" <<SH
#!/usr/bin/env bash
export TOPS_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
cd "$tree"
sweep() { "$venv/bin/python" -m tops.cli sweep "\$@" --workers 2 --seeds-per-process 10; }
sweep "$tune" --out "$repo/results/matched-critic"
sweep paper-scale --out "$repo/results/paper-scale"
sweep studies/matched_critic/sweep.yaml --out "$repo/results/matched-critic"
SH
chmod +x "$work/matched-critic-chain.sh"
nohup "$work/matched-critic-chain.sh" > "$work/matched-critic.log" 2>&1 &
for d in results/matched-critic results/paper-scale; do
  (cd "$repo" && nohup studies/tools/commit_finished_runs.sh "$d" 300 > "$work/commit-$(basename "$d").log" 2>&1 &)
done
echo "started: tail -f $work/matched-critic.log"
