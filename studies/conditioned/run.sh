#!/usr/bin/env bash
# Run (or resume) the conditioned-agent study on this machine, in the background, as
# docs/studies/conditioned.md says: the lock's virtual environment, a worktree of the study's commit,
# every sweep in order, and a committer of finished runs. A re-run skips every committed run.
#
#   studies/conditioned/run.sh COMMIT [WORKDIR, default: the checkout's parent]
set -euo pipefail
repo=$(git rev-parse --show-toplevel)
commit=${1:?give the study commit: git log --diff-filter=A -- docs/studies/conditioned.md}
work=${2:-$(dirname "$repo")}
venv=$work/venv-conditioned
tree=$work/tops-conditioned
. "$repo/studies/tools/study_env.sh"
study_env "$venv" "$tree" "$commit" "$repo/results/conditioned/lock.txt"
cat > "$work/conditioned-chain.sh" <<SH
#!/usr/bin/env bash
export TOPS_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
cd "$tree"
for s in portfolio-conditioned portfolio-single-80k portfolio-single-200k portfolio-single-400k; do
  "$venv/bin/python" -m tops.cli sweep studies/conditioned/\$s.yaml --out "$repo/results/conditioned/\$s" --workers 2 --seeds-per-process 5
done
for s in tabular-conditioned tabular-single-80k tabular-single-200k tabular-single-400k; do
  "$venv/bin/python" -m tops.cli sweep studies/conditioned/\$s.yaml --out "$repo/results/conditioned/\$s" --workers 2 --seeds-per-process 3
done
for s in pendulum-conditioned pendulum-single-40k pendulum-single-100k pendulum-single-200k; do
  "$venv/bin/python" -m tops.cli sweep studies/conditioned/\$s.yaml --out "$repo/results/conditioned/\$s" --workers 2 --seeds-per-process 5
done
SH
chmod +x "$work/conditioned-chain.sh"
nohup "$work/conditioned-chain.sh" > "$work/conditioned.log" 2>&1 &
(cd "$repo" && nohup studies/tools/commit_finished_runs.sh results/conditioned 300 > "$work/commit-conditioned.log" 2>&1 &)
echo "started: tail -f $work/conditioned.log"
