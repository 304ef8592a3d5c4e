#!/usr/bin/env bash
# apps/report_command_test: igev_report on the report fixture (report_fixture_writer), and its errors:
# a missing workspace and a missing or damaged evaluation table exit with status 1 and one line
# naming the problem.
#   report_command_test.sh IGEV_REPORT REPORT_FIXTURE_WRITER
set -euo pipefail
report=$1
writer=$2
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

"$writer" "$dir/ws" "$dir/aligned" "$dir/stereo" "$dir/dtu" "$dir/mvs"
out=$("$report" workspace --workspace "$dir/ws" --aligned "$dir/aligned" --report-max-points 5000)
[[ "$out" == "$dir/ws/report.html ("*" with report/)" ]] || fail "unexpected output: $out"
[ -f "$dir/ws/report/cloud.js" ] || fail "no cloud.js"
grep -q "of 34 300 points shown (budget 5 000" "$dir/ws/report.html" || fail "the page does not state the budget"
for kind in stereo dtu mvs; do
  "$report" "$kind" --dir "$dir/$kind" > /dev/null || fail "igev_report $kind failed"
  [ -f "$dir/$kind/report.html" ] || fail "no $kind/report.html"
done

# Errors: status 1 and one line on stderr.
set +e
err=$("$report" workspace --workspace "$dir/missing" 2>&1 >/dev/null); rc=$?
set -e
[ "$rc" -eq 1 ] || fail "missing workspace: status $rc"
[[ "$err" == "igev_report: error: workspace $dir/missing does not exist" ]] || fail "missing workspace: '$err'"
mkdir -p "$dir/empty"
set +e
err=$("$report" stereo --dir "$dir/empty" 2>&1 >/dev/null); rc=$?
set -e
[ "$rc" -eq 1 ] || fail "missing table: status $rc"
[[ "$err" == "igev_report: bad input: $dir/empty/stereo_eval.json: missing"* ]] || fail "missing table: '$err'"
echo '{"scans": [' > "$dir/dtu/dtu_eval.json"
set +e
err=$("$report" dtu --dir "$dir/dtu" 2>&1 >/dev/null); rc=$?
set -e
[ "$rc" -eq 1 ] || fail "damaged table: status $rc"
[[ "$err" == "igev_report: bad input: $dir/dtu/dtu_eval.json: not valid JSON"* ]] || fail "damaged table: '$err'"
echo "report_command_test: ok"
