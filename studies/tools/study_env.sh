#!/usr/bin/env bash
# Sourced by a study's run.sh: make (once) the study's virtual environment from its lock file and a
# worktree of its commit with the project installed there, both left as they are when present.
#
#   study_env VENV TREE COMMIT LOCK     (paths absolute; REPO: the checkout, set by the caller)
study_env() {
  local venv=$1 tree=$2 commit=$3 lock=$4
  if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
    "$venv/bin/python" -m pip install -q --no-deps -r "$lock"
  fi
  if [ ! -d "$tree" ]; then
    git -C "$repo" worktree add --detach "$tree" "$commit"
    (cd "$tree" && "$venv/bin/python" -m pip install -q --no-deps -e .)
  fi
}
