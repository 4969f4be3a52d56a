#!/usr/bin/env bash
# Opens report pages (`trussclimb replay --html`, `verify --html`) in headless Chromium and
# checks what a person sees there (tools/browser-check/check.mjs, driven by Playwright): no
# script errors and no network request; the 3D canvas is not blank; the time slider moves
# the robot; the plots have the recorded number of points; a failing run's contacts are on
# the timeline at their time and drawn at their position, and clicking one jumps the replay
# there; a cut recording's page opens and says it is incomplete.
#
# Usage: tools/browser-check.sh [TRUSSCLIMB_BINARY]
# Needs Debian's chromium (TRUSSCLIMB_BROWSER_INSTALL=1 installs it with apt-get as root),
# node and npm (playwright-core, pinned in tools/browser-check/package-lock.json, is
# installed there with `npm ci`). Exits 0 on success, 1 when a check fails, 3 (skipped) when
# no Chromium or no playwright-core can be had.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${1:-./target/release/trussclimb}
CHROMIUM=${CHROMIUM:-/usr/bin/chromium}

skip() {
  echo "browser-check: SKIPPED ($1)"
  exit 3
}

if [ ! -x "$CHROMIUM" ] && [ "${TRUSSCLIMB_BROWSER_INSTALL:-0}" = 1 ] &&
  [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
  echo "browser-check: installing chromium (Debian's package)"
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null || true
fi
[ -x "$CHROMIUM" ] || skip "no chromium at $CHROMIUM; TRUSSCLIMB_BROWSER_INSTALL=1 installs Debian's as root"
command -v node >/dev/null && command -v npm >/dev/null || skip "no node and npm"
if [ ! -d tools/browser-check/node_modules/playwright-core ]; then
  npm ci --prefix tools/browser-check --no-audit --no-fund --silent >/dev/null 2>&1 ||
    skip "playwright-core could not be installed with npm ci"
fi

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# A passing run: the shipped recording.
"$BIN" replay recordings/paper-6d-S1.mcap --html "$work/pass.html" --json >"$work/pass-replay.json" 2>/dev/null
# A failing run: paper-5d's S1 as a straight joint-space line from its first to its last
# sample, which the world is built to make hit a pole.
"$BIN" plan paper-5d --step S1 --seed 2 --out "$work/plan.json" >/dev/null
node -e '
const fs = require("fs");
const v = JSON.parse(fs.readFileSync(process.argv[1], "utf8"));
const s = v.steps[0].samples, q0 = s[0].q, q1 = s[s.length - 1].q, n = 400;
v.steps[0].samples = Array.from({ length: n + 1 }, (_, k) =>
  ({ t: 8 * k / n, q: q0.map((a, j) => a * (1 - k / n) + q1[j] * k / n) }));
fs.writeFileSync(process.argv[2], JSON.stringify(v));
' "$work/plan.json" "$work/straight.json"
rc=0
"$BIN" verify paper-5d --plan "$work/straight.json" --record "$work/fail.mcap" \
  --html "$work/fail.html" --json >"$work/fail-verdict.json" || rc=$?
[ "$rc" = 1 ] || { echo "browser-check: the straight plan should fail (exit 1), got $rc"; exit 1; }
# A cut recording: the failing one's first 40 %, as a crash leaves it.
size=$(stat -c %s "$work/fail.mcap")
head -c $((size * 4 / 10)) "$work/fail.mcap" >"$work/cut.partial.mcap"
rc=0
"$BIN" replay "$work/cut.partial.mcap" --html "$work/cut.html" >/dev/null 2>&1 || rc=$?
[ "$rc" = 2 ] || { echo "browser-check: replay of a cut recording should exit 2, got $rc"; exit 1; }
ls -l "$work"/*.html | awk '{print "browser-check: " $5 " bytes " $9}'
CHROMIUM="$CHROMIUM" node tools/browser-check/check.mjs "$work"
