#!/usr/bin/env bash
# Every page of the paper-scale study's report, regenerated from the committed runs into
# docs/studies/paper-scale/ (or OUT_DIR), each headed by its date, machine, commit and command:
#
#   studies/paper_scale/report.sh [OUT_DIR [PAGE...]]
#
# PAGE (e.g. selection.md; "figures" for the figures and tables of tops plot) regenerates only
# those. The commands are those docs/studies/paper-scale.md fixed under "How the report will be made";
# the verdict pages read the final runs of the selection by the plan's reading of the selection
# window (--rule steps), and the -rows pages those of the reading the code followed until
# 2026-12-24 (--rule rows) beside them, for the record. They refuse while any of their final runs
# is incomplete, so run this once all of them are committed.
# Threads are pinned to one per process (the bootstrap and the figures are single-threaded work).
set -euo pipefail
cd "$(git rev-parse --show-toplevel)"
out=${1:-docs/studies/paper-scale}
pages=("${@:2}")
mkdir -p "$out"
export TOPS_NUM_THREADS=1 OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
commit=$(git rev-parse --short HEAD)
[ -z "$(git status --porcelain -- results/paper-scale src)" ] || commit="$commit (with uncommitted changes)"
machine="$(nproc --all)-core CPU, $(awk '/MemTotal/ {printf "%.0f GiB", $2 / 1048576}' /proc/meminfo)"
machine="$machine, $(command -v nvidia-smi >/dev/null && nvidia-smi -L | head -1 || echo 'no GPU')"

lock=results/paper-scale/lock.txt
if diff -q <(pip freeze 2>/dev/null | grep -vE '^(#|-e|tops)' | sort) <(grep -vE '^(#|-e|tops)' "$lock" | grep . | sort) >/dev/null; then
  versions="the lock file's (this environment's \`pip freeze\` equals \`$lock\`)"
else
  versions="NOT the lock file's (\`pip freeze\` differs from \`$lock\`)"
fi

stamp() {  # command: the lines of date, machine, commit, package versions and command
  printf 'Date: %s. Machine: %s. Commit: %s. Package versions: %s, installed by `%s`. Command:\n\n    %s\n\n' \
    "$(date -u +%F)" "$machine" "$commit" "$versions" \
    "pip install torch==2.13.0 && pip install -r $lock && pip install -e \".[all]\" --no-deps" "$1"
}

header() {  # title, command: the lines that head every page
  printf '# %s\n\n' "$1"; stamp "$2"
}

wanted() {  # name: whether to make this page (every page when none is named)
  [ ${#pages[@]} -eq 0 ] || printf '%s\n' "${pages[@]}" | grep -qxF -- "$1"
}

page() {  # file, title, command...: the command's output under its header, written atomically
  local file=$1 title=$2; shift 2
  wanted "$file" || return 0
  local tmp; tmp=$(mktemp "$out/.$file.XXXXXX")
  if { header "$title" "$*"; "$@"; } > "$tmp"; then
    mv "$tmp" "$out/$file"
    echo "page: $out/$file"
  else
    rm -f "$tmp"  # a page whose command failed leaves nothing behind
    return 1
  fi
}

page selection.md "Paper-scale study: the tuning's selection and its sensitivity" \
  python -m studies.paper_scale.selection results/paper-scale
page verdicts.md "Paper-scale study: the verdicts (TOPS with the paper's Q~ critic)" \
  python -m studies.paper_scale.verdicts results/paper-scale/selected --rule steps
page verdicts-v.md "Paper-scale study: the verdicts with the released code's V~ critic" \
  python -m studies.paper_scale.verdicts results/paper-scale/selected --rule steps --critic v
page verdicts-permutation.md "Paper-scale study: the verdicts under permutation tests" \
  python -m studies.paper_scale.verdicts results/paper-scale/selected --rule steps --test permutation
page side-by-side.md "Paper-scale study: the verdicts at 1e6 steps beside those at 3e5" \
  python -m studies.paper_scale.verdicts results/paper-scale/selected --rule steps \
  --beside results/reproduction/selected --names 1e6 3e5
page verdicts-rows.md "Paper-scale study, for the record: the verdicts (Q~) of the selection by the last three rows" \
  python -m studies.paper_scale.verdicts results/paper-scale/selected --rule rows \
  --beside results/paper-scale/selected --beside-rule steps --names rows steps
page verdicts-rows-v.md "Paper-scale study, for the record: the verdicts (V~) of the selection by the last three rows" \
  python -m studies.paper_scale.verdicts results/paper-scale/selected --rule rows --critic v \
  --beside results/paper-scale/selected --beside-rule steps --names rows steps
page reference.md "Paper-scale study: CleanRL's 1e6-step PPO returns beside ours" \
  python -m studies.paper_scale.reference_table results/paper-scale/selected

plot=(python -m tops.cli plot results/paper-scale/selected
  --group npg-family=tops-npg-q,tops-npg-v,mvpi-npg,varac-npg,mvp,npg
  --group ppo-family=tops-ppo-q,tops-ppo-v,mvpi-ppo,varac-ppo,ppo
  --metric return_mean --metric j_lambda_sigma --metric return_var --ci
  --aggregate return_mean --aggregate j_lambda_sigma
  --pair tops-npg-q/tops-npg-v/tops-ppo-q/tops-ppo-v,mvpi-npg/mvpi-ppo/varac-npg/varac-ppo/mvp/npg/ppo
  --out "$out")
wanted figures || exit 0
"${plot[@]}"
for md in "$out"/final_table.md "$out"/learning_table.md "$out"/aggregate*.md; do
  [ -f "$md" ] || continue
  tmp=$(mktemp "$out/.head.XXXXXX")
  if head -c 2 "$md" | grep -q '^# '; then  # a page with its own title: the stamp goes under it
    { head -n 1 "$md"; echo; stamp "${plot[*]}"; tail -n +2 "$md" | sed "1{/^$/d}"; } > "$tmp"
  else
    { header "Paper-scale study: $(basename "$md" .md | tr _ ' ')" "${plot[*]}"; cat "$md"; } > "$tmp"
  fi
  mv "$tmp" "$md"
done
