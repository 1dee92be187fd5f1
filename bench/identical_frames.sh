#!/usr/bin/env bash
# Refactor check: runs the fixed scenes of bench/identity/ at --threads 1 with the working
# tree's binary and with the binary of a reference revision, and compares every written file
# (frames, walls.json) byte for byte. summary.json differs only by its timings and is compared
# without them.
#
#   bash bench/identical_frames.sh [REV]      # REV defaults to HEAD
#
# Exit status 0 when every file is identical; the differing files are listed otherwise.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
REV="${1:-HEAD}"
WORK="$ROOT/target/identity"
rm -rf "$WORK/runs" && mkdir -p "$WORK/runs"

cargo build --release --locked --quiet
NEW="$ROOT/target/release/polywall"
SHA="$(git rev-parse "$REV")"
OLD="$WORK/polywall-$SHA"
if [ ! -x "$OLD" ]; then
  rm -rf "$WORK/tree" && git worktree add -q --detach "$WORK/tree" "$SHA"
  (cd "$WORK/tree" && CARGO_TARGET_DIR="$WORK/target" cargo build --release --locked --quiet)
  cp "$WORK/target/release/polywall" "$OLD"
  git worktree remove --force "$WORK/tree"
fi

status=0
for scene in bench/identity/*.toml; do
  name="$(basename "$scene" .toml)"
  for side in old new; do
    bin="$OLD"; [ "$side" = new ] && bin="$NEW"
    "$bin" run "$scene" --out "$WORK/runs/$side/$name" --threads 1 --quiet
    python3 - "$WORK/runs/$side/$name/summary.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
for k in ("wall_seconds", "particle_steps_per_second", "seconds_per_phase"):
    s.pop(k, None)
json.dump(s, open(sys.argv[1] + ".physics", "w"), indent=1, sort_keys=True)
PY
  done
  files=0
  while IFS= read -r f; do
    rel="${f#"$WORK/runs/old/$name/"}"
    [ "$rel" = summary.json ] && continue
    files=$((files + 1))
    if ! cmp -s "$f" "$WORK/runs/new/$name/$rel"; then
      echo "DIFFERS: $name/$rel"; status=1
    fi
  done < <(find "$WORK/runs/old/$name" -type f | sort)
  new_files=$(find "$WORK/runs/new/$name" -type f ! -name summary.json | wc -l)
  [ "$new_files" -eq "$files" ] || { echo "DIFFERS: $name has $new_files files, reference $files"; status=1; }
  echo "$name: $files files compared against $(git rev-parse --short "$SHA")"
done
[ "$status" -eq 0 ] && echo "identical: every frame and wall file matches byte for byte"
exit "$status"
