#!/usr/bin/env bash
# Whether two checkouts train the same: five short fixed-seed runs (Q~ and V~ critics, NPG and PPO
# actors, TOPS, MVPI and VARAC, Box and Discrete actions) from each, their evaluations.csv and
# final.json compared byte for byte. The matched-critic study's reuse check (docs/studies/matched-critic.md).
#
#   studies/matched_critic/same_runs.sh OLD_CHECKOUT NEW_CHECKOUT
set -euo pipefail
old=$(cd "${1:?usage: $0 OLD_CHECKOUT NEW_CHECKOUT}" && pwd); new=$(cd "${2:?}" && pwd)
out=$(mktemp -d)
export TOPS_NUM_THREADS=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1
specs=("tops-ppo Hopper-v5 --set critic=q --set action_noise=0.1" "tops-npg CartPole-v1" "varac-ppo Pendulum-v1"
       "mvpi-ppo Pendulum-v1 --set critic=q" "tops-npg Pendulum-v1 --set critic=v")
status=0
for spec in "${specs[@]}"; do
  read -r -a words <<< "$spec"
  for side in old new; do
    root=${!side}
    (cd "$root" && PYTHONPATH=src python -m tops.cli train --algo "${words[0]}" --env "${words[1]}" --steps 8192 \
      --eval-interval 4096 --eval-episodes 3 --final-eval-episodes 3 --quiet --out "$out/$side/${words[0]}-${words[1]}" \
      "${words[@]:2}" > /dev/null)
  done
  name="${words[0]}-${words[1]}"
  if cmp -s "$out/old/$name/evaluations.csv" "$out/new/$name/evaluations.csv" && cmp -s "$out/old/$name/final.json" "$out/new/$name/final.json"; then
    echo "same: $spec"
  else
    echo "DIFFERENT: $spec"; status=1
  fi
done
rm -rf "$out"
exit $status
