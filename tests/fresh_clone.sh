#!/usr/bin/env bash
# Fresh-clone check (issue 19): what a newcomer does, following only the README.
#
# Clones this repository's HEAD into a temporary folder (with ../shared beside it, as CI
# has it), then runs the README's two set-up commands exactly as written there (the lines
# after <!-- main-command --> and <!-- test-command -->), each creating its own new
# virtual environment, and checks what they print:
#   main command: exit 0; the progress lines on stderr (one per stage, first run says it
#                 compiles); the parameter table; the lines saying where the JSON and the
#                 HTML report are, and those files, valid;
#   test command: exit 0 and pytest's "passed" summary.
# FRESH_CLONE_PYTEST_ARGS (e.g. "tests/cli -x") is appended to the test command to run a
# part of the suite; FRESH_CLONE_KEEP=1 keeps the folder. Slow (installs everything):
# tests/test_fresh_clone.py runs it under `pytest -m slow`.
set -uo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
work=$(mktemp -d "${TMPDIR:-/tmp}/fprlog-fresh-clone.XXXXXX")
cleanup() { [ "${FRESH_CLONE_KEEP:-0}" = 1 ] || rm -rf "$work"; }
trap cleanup EXIT
fail() { echo "fresh_clone: FAIL: $*" >&2; exit 1; }

git clone -q "$repo" "$work/main" || fail "git clone"
[ -d "$repo/../shared" ] && ln -s "$(cd "$repo/../shared" && pwd)" "$work/shared"
cd "$work/main" || fail "cd"
readme_cmd() { awk -v m="<!-- $1 -->" '$0 ~ m {getline; while ($0 !~ /^ *[a-z]/) getline; print; exit}' README.md; }
main_cmd=$(readme_cmd main-command)
test_cmd=$(readme_cmd test-command)
[ -n "$main_cmd" ] || fail "no main command in README.md"
[ -n "$test_cmd" ] || fail "no test command in README.md"
# the commands run with a clean environment's PATH (no venv of ours active)
unset VIRTUAL_ENV PYTHONPATH
export PATH=$(echo "$PATH" | tr ':' '\n' | grep -v '/\.venv/bin$' | paste -sd: -)

echo "+ $main_cmd"
t0=$(date +%s)
bash -c "$main_cmd" </dev/null >"$work/main.out" 2>"$work/main.err"
rc=$?
echo "  exit $rc after $(( $(date +%s) - t0 )) s"
[ "$rc" -eq 0 ] || { tail -20 "$work/main.err" >&2; fail "main command exit $rc"; }
out="$work/main.out"; err="$work/main.err"
grep -q '^parameter  *unit  *estimate  *1-sigma' "$out" || fail "no parameter table on stdout"
grep -q '^gyro_bias_x  *deg/s ' "$out" || fail "no gyro_bias_x row"
grep -q 'gain - 1, in %' "$out" || fail "the gain column is not explained"
grep -q '^HTML report written to m3_plane.html$' "$out" || fail "output does not say where the HTML report is"
grep -q '^result (JSON) written to m3_plane.json$' "$out" || fail "output does not say where the JSON is"
[ -s m3_plane.html ] && [ -s m3_plane.json ] || fail "report files missing"
grep -q $'\r' "$err" && fail "carriage returns in redirected stderr"
grep -q '^fprlog calibrate: \[1/8\] read' "$err" || fail "no per-stage progress lines on stderr"
grep -q 'compiling kernels, first run only' "$err" || fail "first run does not say it compiles"
.venv/bin/python - <<'EOF' || fail "m3_plane.json is not a valid fprlog.calibration/1 report"
import json, sys
from fprlog.report.json_report import validate_report
errors = validate_report(json.load(open("m3_plane.json")))
sys.exit(1 if errors else 0)
EOF
grep -q '<section id="parameters">' m3_plane.html || fail "HTML report has no parameter section"
echo "  main command: table, progress and report locations as the README says"
sed -n '/^parameter /,/^$/p' "$out" | head -20

cmd="$test_cmd ${FRESH_CLONE_PYTEST_ARGS:-}"
echo "+ $cmd"
t0=$(date +%s)
bash -c "$cmd" </dev/null >"$work/test.out" 2>&1
rc=$?
echo "  exit $rc after $(( $(date +%s) - t0 )) s"
tail -3 "$work/test.out"
[ "$rc" -eq 0 ] || fail "test command exit $rc"
tail -1 "$work/test.out" | grep -q 'passed' || fail "no pytest summary"
echo "fresh_clone: OK"
