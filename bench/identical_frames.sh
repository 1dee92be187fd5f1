#!/usr/bin/env bash
# Refactor check: runs the fixed scenes of bench/identity/ at --threads 1 with the working
# tree's binary and with the binary of a reference revision, and compares every file the
# reference wrote (frames, walls.json) byte for byte; files only the new binary writes (new
# formats) are listed, not compared. summary.json is compared without its timings, on the keys
# both versions write.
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
  python3 - "$WORK/runs/old/$name/summary.json.physics" "$WORK/runs/new/$name/summary.json.physics" <<'PY'
import json, sys
old, new = (json.load(open(p)) for p in sys.argv[1:])
for k in set(old) & set(new):
    for d in (old, new):
        d.setdefault("_common", {})[k] = d[k]
json.dump(old["_common"], open(sys.argv[1], "w"), indent=1, sort_keys=True)
json.dump(new["_common"], open(sys.argv[2], "w"), indent=1, sort_keys=True)
PY
  files=0
  while IFS= read -r f; do
    rel="${f#"$WORK/runs/old/$name/"}"
    # summary.json is compared without its timings, run.json holds the start time
    [ "$rel" = summary.json ] && continue
    [ "$rel" = run.json ] && continue
    files=$((files + 1))
    if ! cmp -s "$f" "$WORK/runs/new/$name/$rel"; then
      echo "DIFFERS: $name/$rel"; status=1
    fi
  done < <(find "$WORK/runs/old/$name" -type f | sort)
  extra=$(cd "$WORK/runs/new/$name" && find . -type f | sort | while read -r f; do
    [ -e "$WORK/runs/old/$name/$f" ] || echo "$f"; done | wc -l)
  [ "$extra" -eq 0 ] || echo "$name: $extra files only the new binary writes (not compared)"
  echo "$name: $files files compared against $(git rev-parse --short "$SHA")"
done
[ "$status" -eq 0 ] && echo "identical: every frame and wall file matches byte for byte"
exit "$status"
