#!/usr/bin/env bash
# Run the tests an issue added against the source tree from before the issue: does each new
# test fail where the defect it covers was still there?
#
#   scripts/tests_against.sh OLD_REV NEW_REV [TEST_PATH ...]
#
# OLD_REV: the source under test (e.g. main when the issue was filed); NEW_REV: the revision
# whose tests/ are used (e.g. the issue branch's last commit). A worktree of OLD_REV
# ($SANM_AGAINST_DIR, default /tmp/sanm-against-<OLD_REV>; kept for the next call, remove it
# with `git worktree remove --force DIR`) is built (make setup: its own venv from OLD_REV's
# requirements, ~6 min the first time) and gets NEW_REV's tests/; the test ids that NEW_REV
# has and OLD_REV had not (in TEST_PATH, default tests/; a module that cannot be collected on
# the old source counts as its path) are run there, each printed with its outcome, then the
# counts (TEST_LIMIT [s, default 300] bounds each test: a hang is TIMEOUT). Exit 0 whatever the
# outcomes: it is a report.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
[ $# -ge 2 ] || { echo "usage: scripts/tests_against.sh OLD_REV NEW_REV [TEST_PATH ...]" >&2; exit 2; }
old=$(git -C "$here" rev-parse --verify -q "$1^{commit}") || { echo "tests_against: no revision $1" >&2; exit 2; }
new=$(git -C "$here" rev-parse --verify -q "$2^{commit}") || { echo "tests_against: no revision $2" >&2; exit 2; }
shift 2
paths=("${@:-tests}")
wt=${SANM_AGAINST_DIR:-/tmp/sanm-against-$(git -C "$here" rev-parse --short "$old")}
ids=$(mktemp -d /tmp/sanm-against-ids.XXXXXX)
trap 'rm -rf "$ids"' EXIT
if [ ! -d "$wt" ]; then
  git -C "$here" worktree add --detach -q "$wt" "$old"
fi
[ "$(git -C "$wt" rev-parse HEAD)" = "$old" ] || { echo "tests_against: $wt is not at $old" >&2; exit 2; }
if ! (cd "$wt" && make setup > "$ids/setup.log" 2>&1); then
  grep -v '^WARNING: Location' "$ids/setup.log" | tail -20 >&2
  echo "tests_against: make setup failed in $wt" >&2
  exit 1
fi

in_wt() {   # run "$@" in the worktree's environment (env.sh is not written for set -u)
  (cd "$wt" && set +eu && source scripts/env.sh >/dev/null 2>&1 && "$@")
}
collect() {   # the test ids of the worktree's tests/ (of those TEST_PATHs it has), one per line
  local have=() p
  for p in "${paths[@]}"; do [ -e "$wt/$p" ] && have+=("$p"); done
  [ ${#have[@]} -gt 0 ] || return 0
  { in_wt python -m pytest -q --collect-only -p no:cacheprovider "${have[@]}" 2>&1 || true; } \
    | sed -n -e '/::/p' -e 's/^ERROR \(tests\/[^ ]*\.py\).*/\1/p' | LC_ALL=C sort -u
}
git -C "$wt" checkout -q "$old" -- tests pytest.ini
git -C "$wt" clean -fdq -- tests
collect > "$ids/old"
rm -rf "$wt/tests"
git -C "$here" archive "$new" tests pytest.ini | tar -x -C "$wt"
collect > "$ids/new"
LC_ALL=C comm -13 "$ids/old" "$ids/new" > "$ids/added"
echo "# tests of $(git -C "$here" rev-parse --short "$new") that $(git -C "$here" rev-parse --short "$old") had not: $(wc -l < "$ids/added") (of $(wc -l < "$ids/old") there before)"
if [ -s "$ids/added" ]; then
  # one pytest a test, each within TEST_LIMIT s: a defect may be a hang (e.g. a wait that never
  # ends), which then counts as TIMEOUT
  mapfile -t added < "$ids/added"
  for id in "${added[@]}"; do
    rc=0
    in_wt timeout "${TEST_LIMIT:-300}" python -m pytest -q -p no:cacheprovider -o addopts="" \
      --continue-on-collection-errors "$id" > "$ids/one.log" 2>&1 || rc=$?
    if [ "$rc" = 124 ]; then o=TIMEOUT
    elif grep -qE '(^| )[0-9]+ error' "$ids/one.log"; then o=ERROR
    elif grep -qE '(^| )[0-9]+ failed' "$ids/one.log"; then o=FAILED
    elif grep -qE '(^| )[0-9]+ passed' "$ids/one.log"; then o=PASSED
    else o=ERROR; fi
    echo "$o $id" | tee -a "$ids/outcomes"
  done
  for o in PASSED FAILED ERROR TIMEOUT; do
    printf '%s: %s\n' "$o" "$(grep -c "^$o " "$ids/outcomes" || true)"
  done
fi
# the worktree's tests/ back to OLD_REV's (the worktree stays for the next call)
rm -rf "$wt/tests"
git -C "$wt" checkout -q "$old" -- tests pytest.ini
