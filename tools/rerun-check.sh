#!/usr/bin/env bash
# Checks a recording with Rerun itself: `rerun mcap convert`, then `rerun rrd print`, must
# list the URDF's geometry entities (from /robot_description) and /tf transforms whose child
# frames are the URDF's links, the frames those entities are attached to.
#
# Usage: tools/rerun-check.sh [TRUSSCLIMB_BINARY]
# Needs the `rerun` CLI of rerun-sdk 0.41 (pip install 'rerun-sdk==0.41.*'). With
# TRUSSCLIMB_RERUN_INSTALL=1 it installs that into a virtual environment under
# target/rerun-venv when `rerun` is not on PATH. Exits 0 on success, 1 when Rerun does not
# show what it should, 3 (skipped) when no Rerun is available.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${1:-./target/release/trussclimb}
RERUN_VERSION="0.41"

rerun_cli() {
  if command -v rerun >/dev/null && rerun --version 2>/dev/null | grep "rerun.* $RERUN_VERSION\." >/dev/null; then
    echo rerun
  elif [ -x target/rerun-venv/bin/rerun ]; then
    echo target/rerun-venv/bin/rerun
  elif [ "${TRUSSCLIMB_RERUN_INSTALL:-0}" = 1 ]; then
    if python3 -m venv target/rerun-venv >&2 &&
      target/rerun-venv/bin/pip install --quiet "rerun-sdk==$RERUN_VERSION.*" >&2; then
      echo target/rerun-venv/bin/rerun
    else
      rm -rf target/rerun-venv
    fi
  fi
}
RERUN=$(rerun_cli || true)
if [ -z "$RERUN" ]; then
  echo "rerun-check: SKIPPED (no rerun $RERUN_VERSION on PATH, none installed; TRUSSCLIMB_RERUN_INSTALL=1 installs it)"
  exit 3
fi

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$BIN" verify paper-6d --step S1 --seed 1 --record "$work/run.mcap" >/dev/null
"$RERUN" mcap convert "$work/run.mcap" -o "$work/run.rrd" 2>/dev/null
"$RERUN" rrd print "$work/run.rrd" >"$work/summary.txt" 2>/dev/null
"$RERUN" rrd print -vvv "$work/run.rrd" >"$work/full.txt" 2>/dev/null

fail=0
# Every URDF link with collision geometry has an entity under /<robot>/collision_geometries.
links_with_geometry=$(python3 - urdf/climbot6d.urdf <<'EOF'
import sys, xml.etree.ElementTree as ET
root = ET.parse(sys.argv[1]).getroot()
print(" ".join(l.get("name") for l in root.findall("link") if l.find("collision") is not None))
EOF
)
for link in $links_with_geometry; do
  if ! grep -q "/collision_geometries/[a-z]*/$link/" "$work/summary.txt"; then
    echo "rerun-check: no collision geometry entity for link $link"
    fail=1
  fi
done
# /tf arrives as Transform3D with named child frames, one per link.
if ! grep -q -- "- /tf - data columns: \[Transform3D:child_frame" "$work/summary.txt"; then
  echo "rerun-check: /tf is not imported as Transform3D with child frames"
  fail=1
fi
for link in $links_with_geometry; do
  if ! grep -q "\[$link\]" "$work/full.txt"; then
    echo "rerun-check: frame $link is never named in the converted recording"
    fail=1
  fi
done
n=$(echo "$links_with_geometry" | wc -w)
if [ "$fail" = 0 ]; then
  echo "rerun-check: PASS ($("$RERUN" --version | head -1 | cut -d" " -f1-2)): $n links' collision geometry from /robot_description, moved by /tf"
fi
exit "$fail"
